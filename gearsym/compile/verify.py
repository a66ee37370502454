"""Checks a shared library's bytes before anything maps them into the process.

``dlopen`` of a truncated library can kill the process with SIGBUS, and a
library that is not one (empty, garbage, an executable) fails or misbehaves
in ways no ``except`` can catch. :func:`library_problem` reads the file once
and checks, in order: its size (non-empty, plausible), its SHA-256 against
the stored one, and its executable-format header for this platform (ELF,
Mach-O or PE), including that every segment and table the header names lies
inside the file, which is what a truncation breaks.
"""

from __future__ import annotations

import hashlib
import struct
import sys
import os
import stat
from pathlib import Path

MIN_SIZE = 1024
"""No real shared library is smaller than this many bytes."""
MAX_SIZE = 1 << 30
"""Nor larger than this (1 GiB)."""

_ELF_MAGIC = b"\x7fELF"
_MACHO_MAGICS = {b"\xcf\xfa\xed\xfe": 64, b"\xce\xfa\xed\xfe": 32}  # little-endian thin Mach-O
_FAT_MAGIC = b"\xca\xfe\xba\xbe"  # universal (fat) Mach-O, big-endian header
_PE_MAGIC = b"MZ"


def host_format(platform: str | None = None) -> str:
    """``"elf"``, ``"macho"`` or ``"pe"``: the shared-library format of ``platform`` (default: this one)."""
    platform = sys.platform if platform is None else platform
    if platform == "darwin":
        return "macho"
    if platform in ("win32", "cygwin", "msys"):
        return "pe"
    return "elf"


def digest(data: bytes) -> str:
    """The SHA-256 of ``data`` as hex."""
    return hashlib.sha256(data).hexdigest()


def library_problem(path: Path, *, checksum: str | None = None, platform: str | None = None) -> str | None:
    """Why the file at ``path`` must not be loaded, or ``None`` if it looks like a sound library.

    Parameters
    ----------
    path : Path
        The library file.
    checksum : str, optional
        The expected SHA-256 (hex); not compared when ``None``.
    platform : str, optional
        A ``sys.platform`` value choosing the expected format; default this one.

    Returns
    -------
    str or None
        A short reason ("is empty", "is truncated (...)", ...) that reads
        after the file's name, or ``None``.
    """
    problem = trust_problem(Path(path))
    if problem:
        return problem
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        return "is missing"
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    return bytes_problem(data, checksum=checksum, platform=platform)


def trust_problem(path: Path) -> str | None:
    """Why a file (or directory) could have been written by someone else, or ``None``.

    Loading a library runs its code, and a checksum written beside it by the
    same hand proves nothing. So a cached library, or the directory that holds
    it, must belong to this user and be writable by no one else: otherwise it
    is rebuilt (a directory, replaced by a private temporary one). POSIX only;
    elsewhere the file system's own permissions decide.
    """
    if not hasattr(os, "getuid"):
        return None
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        return f"cannot be inspected ({exc.strerror or exc})"
    if stat.S_ISLNK(info.st_mode):
        return "is a symbolic link"
    if info.st_uid != os.getuid():
        return f"belongs to another user (uid {info.st_uid})"
    if info.st_mode & 0o022:
        return "can be written by other users"
    return None


def bytes_problem(data: bytes, *, checksum: str | None = None, platform: str | None = None) -> str | None:
    """:func:`library_problem` for bytes already read."""
    if not data:
        return "is empty"
    if len(data) < MIN_SIZE:
        return f"is implausibly small ({len(data)} bytes)"
    if len(data) > MAX_SIZE:
        return f"is implausibly large ({len(data)} bytes)"
    if checksum is not None and digest(data) != checksum.strip().lower():
        return "does not match its recorded SHA-256"
    kind = host_format(platform)
    check = {"elf": _elf_problem, "macho": _macho_problem, "pe": _pe_problem}[kind]
    return check(data)


def _fits(offset: int, length: int, size: int) -> bool:
    return 0 <= offset and 0 <= length and offset + length <= size


def _truncated(what: str, end: int, size: int) -> str:
    return f"is truncated ({what} ends at byte {end}, the file has {size})"


def _elf_problem(data: bytes) -> str | None:
    if data[:4] != _ELF_MAGIC:
        return "is not an ELF shared library (no ELF magic)"
    size = len(data)
    bits = {1: 32, 2: 64}.get(data[4])
    order = {1: "<", 2: ">"}.get(data[5])
    if bits is None or order is None:
        return "has a corrupt ELF header (unknown class or byte order)"
    host_bits = struct.calcsize("P") * 8
    if bits != host_bits or order != ("<" if sys.byteorder == "little" else ">"):
        return f"is a {bits}-bit {'little' if order == '<' else 'big'}-endian ELF file, not one for this machine"
    if bits == 64:
        header, (phoff, shoff), (phentsize, phnum, shentsize, shnum) = 64, \
            struct.unpack_from(order + "QQ", data, 32), struct.unpack_from(order + "HHHH", data, 54)
    else:
        header, (phoff, shoff), (phentsize, phnum, shentsize, shnum) = 52, \
            struct.unpack_from(order + "II", data, 28), struct.unpack_from(order + "HHHH", data, 42)
    if size < header:
        return _truncated("the ELF header", header, size)
    (e_type,) = struct.unpack_from(order + "H", data, 16)
    if e_type != 3:  # ET_DYN
        return f"is an ELF file of type {e_type}, not a shared library"
    if phentsize < (56 if bits == 64 else 32):
        return "has a corrupt ELF header (program header entries too small)"
    if phnum == 0 or not _fits(phoff, phentsize * phnum, size):
        return _truncated("the program header table", phoff + phentsize * phnum, size)
    if shoff and not _fits(shoff, shentsize * shnum, size):
        return _truncated("the section header table", shoff + shentsize * shnum, size)
    loads = 0
    for i in range(phnum):
        at = phoff + i * phentsize
        if bits == 64:
            (p_type,) = struct.unpack_from(order + "I", data, at)
            (p_offset,) = struct.unpack_from(order + "Q", data, at + 8)
            (p_filesz,) = struct.unpack_from(order + "Q", data, at + 32)
        else:
            (p_type, p_offset) = struct.unpack_from(order + "II", data, at)
            (p_filesz,) = struct.unpack_from(order + "I", data, at + 16)
        loads += p_type == 1  # PT_LOAD
        if p_filesz and not _fits(p_offset, p_filesz, size):
            return _truncated(f"segment {i}", p_offset + p_filesz, size)
    if not loads:
        return "is an ELF file with nothing to load"
    return None


def _macho_problem(data: bytes) -> str | None:
    size = len(data)
    if data[:4] == _FAT_MAGIC:
        (narch,) = struct.unpack_from(">I", data, 4)
        if not _fits(8, 20 * narch, size):
            return _truncated("the universal header", 8 + 20 * narch, size)
        for i in range(narch):
            offset, length = struct.unpack_from(">II", data, 8 + 20 * i + 8)
            if not _fits(offset, length, size):
                return _truncated(f"architecture {i}", offset + length, size)
        return None if narch else "is a universal Mach-O file with no architecture"
    bits = _MACHO_MAGICS.get(data[:4])
    if bits is None:
        return "is not a Mach-O shared library (no Mach-O magic)"
    header = 32 if bits == 64 else 28
    filetype, ncmds, sizeofcmds = struct.unpack_from("<III", data, 12)
    if filetype != 6:  # MH_DYLIB
        return f"is a Mach-O file of type {filetype}, not a dynamic library"
    if not _fits(header, sizeofcmds, size):
        return _truncated("the load commands", header + sizeofcmds, size)
    at = header
    for i in range(ncmds):
        if not _fits(at, 8, header + sizeofcmds):
            return "has corrupt Mach-O load commands"
        cmd, cmdsize = struct.unpack_from("<II", data, at)
        if cmdsize < 8:
            return "has corrupt Mach-O load commands"
        if cmd == 0x19 and _fits(at, 72, size):  # LC_SEGMENT_64
            fileoff, filesize = struct.unpack_from("<QQ", data, at + 40)
        elif cmd == 0x1 and _fits(at, 56, size):  # LC_SEGMENT
            fileoff, filesize = struct.unpack_from("<II", data, at + 32)
        else:
            fileoff = filesize = 0
        if filesize and not _fits(fileoff, filesize, size):
            return _truncated(f"segment {i}", fileoff + filesize, size)
        at += cmdsize
    return None


def _pe_problem(data: bytes) -> str | None:
    size = len(data)
    if data[:2] != _PE_MAGIC:
        return "is not a PE library (no MZ header)"
    (pe,) = struct.unpack_from("<I", data, 0x3C)
    if not _fits(pe, 24, size) or data[pe:pe + 4] != b"PE\0\0":
        return "is not a PE library (no PE signature)"
    coff = pe + 4
    nsections, = struct.unpack_from("<H", data, coff + 2)
    optional, characteristics = struct.unpack_from("<HH", data, coff + 16)
    if not characteristics & 0x2000:  # IMAGE_FILE_DLL
        return "is a PE file but not a DLL"
    table = coff + 20 + optional
    if not _fits(table, 40 * nsections, size):
        return _truncated("the section table", table + 40 * nsections, size)
    for i in range(nsections):
        raw_size, raw_offset = struct.unpack_from("<II", data, table + 40 * i + 16)
        if raw_size and not _fits(raw_offset, raw_size, size):
            return _truncated(f"section {i}", raw_offset + raw_size, size)
    return None
