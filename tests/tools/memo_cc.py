"""A compiler front for the test suite: an identical compile is done once per run (as ccache does).

The suite builds the same few models again and again into fresh caches (that is what the cache tests
test). This front runs the real compiler (``GEARSYM_TEST_REAL_CC``) for every command it does not know
and for the first compile of each source; a later compile with the same arguments and the same source
folder contents gets a copy of the first one's output. gearsym's own build path (its sources, its
command, its checks of the library) runs every time: only the compiler process is spared.

Usage: ``memo_cc.py <any compiler arguments>``; the store is ``GEARSYM_TEST_CC_STORE``.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path


def _key(real: list[str], args: list[str]) -> str | None:
    """The compile's identity: the compiler, the arguments but the output path, every file of the source folders."""
    digest = hashlib.sha256()
    for word in real:
        digest.update(b"cc\0" + word.encode() + b"\0")
    folders: set[Path] = set()
    skip = False
    for word in args:
        if skip:
            skip = False
            digest.update(b"-o <output>\0")
            continue
        if word == "-o":
            skip = True
            continue
        path = Path(word)
        if path.suffix == ".c" and path.is_file():
            folders.add(path.resolve().parent)
            digest.update(b"src\0" + path.name.encode() + b"\0")
        else:
            digest.update(b"arg\0" + word.encode() + b"\0")
    if not folders:
        return None
    for folder in sorted(folders):
        for item in sorted(folder.iterdir()):
            if item.is_file() and not item.is_symlink():
                digest.update(b"file\0" + item.name.encode() + b"\0" + hashlib.sha256(item.read_bytes()).digest())
    return digest.hexdigest()


def main(args: list[str]) -> int:
    real = shlex.split(os.environ["GEARSYM_TEST_REAL_CC"])
    store = Path(os.environ["GEARSYM_TEST_CC_STORE"])
    if "-o" not in args or args.index("-o") + 1 >= len(args):
        return subprocess.run([*real, *args]).returncode
    target = Path(args[args.index("-o") + 1])
    key = _key(real, args)
    kept = store / f"{key}.out" if key else None
    if kept is not None and kept.is_file():
        shutil.copyfile(kept, target)
        return 0
    code = subprocess.run([*real, *args]).returncode
    if code == 0 and kept is not None and target.is_file():
        part = store / f"{key}.{os.getpid()}.part"
        shutil.copyfile(target, part)
        os.replace(part, kept)
    return code


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
