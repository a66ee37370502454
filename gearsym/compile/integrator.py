"""The checks of one integrator call, shared by both backends (:meth:`~gearsym.compile.library.CLibrary.integrate`).

The C integrators write through every pointer they are given, so an array of
the wrong type, shape or layout would corrupt memory rather than fail. Every
array is checked against the model's sizes before the call, and ``opt[]`` and
``info[]`` are made here, in the layout of :mod:`gearsym.abi`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from gearsym.abi import Info, Opt
from gearsym.errors import ArgumentError

MAX_STEPS = 2**31 - 1   # a C int


def _array(problems: list[str], name: str, a, shape: tuple, *, dtype=np.float64, at_least: bool = False,
           optional: bool = True, written: bool = True) -> None:
    if a is None:
        if not optional:
            problems.append(f"{name} is needed")
        return
    if not isinstance(a, np.ndarray) or a.dtype != dtype or not a.flags.c_contiguous or \
            (written and not a.flags.writeable):
        kind = "a writeable" if written else "a"
        problems.append(f"{name} must be {kind} C-contiguous numpy array of {np.dtype(dtype).name}")
        return
    if a.ndim != len(shape) or any(s != w for s, w in zip(a.shape[1:], shape[1:])) or \
            (a.shape[0] < shape[0] if at_least else a.shape[0] != shape[0]):
        problems.append(f"{name} must have the shape {shape}{' (or more rows)' if at_least else ''}, not {a.shape}")


def _every(problems: list[str], opt: np.ndarray, steps: int) -> int:
    """``opt[Opt.RECORD_EVERY]`` as a stride (0: 1), a problem added unless it is a whole number dividing
    ``steps``."""
    every = opt[Opt.RECORD_EVERY]
    if every == 0:
        return 1
    if not (every >= 1 and every == int(every) and int(steps) % int(every) == 0):
        problems.append(f"options[Opt.RECORD_EVERY] = {every:g} must be a whole number dividing steps = {steps}")
        return 1
    return int(every)


def _steps_and_options(problems: list[str], steps, options: Mapping[Opt, float]) -> tuple[int, np.ndarray, int, int]:
    """``(steps, opt[], renorm, record stride)`` of a call, a problem added for a step count that is no whole number
    in ``[1, MAX_STEPS]`` (then taken as 1, so that the arrays' checks can go on) and for an option not keyed by
    :class:`~gearsym.abi.Opt`."""
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or not 1 <= steps <= MAX_STEPS:
        problems.append(f"steps must be a whole number in [1, {MAX_STEPS}], not {steps!r}")
        steps = 1
    opt = np.zeros(len(Opt))
    for key, value in options.items():
        if not isinstance(key, Opt):
            problems.append(f"options are keyed by gearsym.abi.Opt, not {key!r}")
            continue
        opt[key] = float(value)
    return steps, opt, int(opt[Opt.RENORM]), _every(problems, opt, steps)


def checked_call(library, *, method: str, steps: int, y, p, phi, record, logs, event_log, side,
                 options: Mapping[Opt, float], methods: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Check the arrays of one call on ``library`` (its ``n_state``, ``n_param``, ``n_derived``, ``n_switching``)
    and return its ``opt[]`` (from ``options``, by :class:`~gearsym.abi.Opt`; the others 0) and a zeroed ``info[]``.

    Raises
    ------
    ArgumentError
        Every problem found, at once.
    """
    problems = []
    if method not in methods:
        problems.append(f"method must be one of {', '.join(methods)}, not {method!r}")
    steps, opt, renorm, every = _steps_and_options(problems, steps, options)
    n = library.n_state
    _array(problems, "y", y, (n,), optional=False)
    _array(problems, "p", p, (library.n_param + library.n_derived,), at_least=True, optional=False, written=False)
    _array(problems, "phi", phi, (n, n), optional=not renorm)
    _array(problems, "record", record, (int(steps) // every + 1, n), at_least=True)
    _array(problems, "logs", logs, (int(steps) // renorm if renorm > 0 else 0, n), at_least=True,
           optional=not renorm)
    _array(problems, "event_log", event_log, (0, 3 + n), at_least=True)
    _array(problems, "side", side, (max(library.n_switching, 1),), dtype=np.intc, optional=False)
    if renorm and int(steps) % renorm:
        problems.append(f"options[Opt.RENORM] = {renorm} must divide steps = {steps}")
    if problems:
        raise ArgumentError(problems)
    return opt, np.zeros(len(Info))


def checked_lanes(library, *, lanes: int, steps: int, t0, t1, y, p, p_stride: int, phi, record, logs, event_log,
                  side, options: Mapping[Opt, float]) -> tuple[np.ndarray, np.ndarray]:
    """The checks of one ``gs_rk4_lanes`` call (:data:`gearsym.abi.LANE_ARGS`): every array with the lanes as its
    first axis and one lane's shape (that of :func:`checked_call`) after it; returns ``opt[]`` and a zeroed
    ``info[]`` of shape ``(lanes, GS_N_INFO)``.

    Raises
    ------
    ArgumentError
        Every problem found, at once.
    """
    problems = []
    if isinstance(lanes, bool) or not isinstance(lanes, (int, np.integer)) or not 1 <= lanes <= 2**20:
        problems.append(f"lanes must be a whole number in [1, 2**20], not {lanes!r}")
        lanes = 1
    steps, opt, renorm, every = _steps_and_options(problems, steps, options)
    n, width = library.n_state, library.n_param + library.n_derived
    if p_stride not in (0, width) or isinstance(p_stride, bool):
        problems.append(f"p_stride must be 0 (one p for every lane) or {width}, not {p_stride!r}")
        p_stride = width
    _array(problems, "t0", t0, (lanes,), optional=False, written=False)
    _array(problems, "t1", t1, (lanes,), optional=False, written=False)
    _array(problems, "y", y, (lanes, n), optional=False)
    _array(problems, "p", p, (width,) if p_stride == 0 else (lanes, width), optional=False, written=False)
    _array(problems, "phi", phi, (lanes, n, n), optional=not renorm)
    _array(problems, "record", record, (lanes, int(steps) // every + 1, n))
    _array(problems, "logs", logs, (lanes, int(steps) // renorm if renorm > 0 else 0, n), optional=not renorm)
    _array(problems, "event_log", event_log, (lanes, event_log.shape[1] if isinstance(event_log, np.ndarray)
                                              and event_log.ndim == 3 else 0, 3 + n))
    _array(problems, "side", side, (lanes, max(library.n_switching, 1)), dtype=np.intc, optional=False)
    if renorm and int(steps) % renorm:
        problems.append(f"options[Opt.RENORM] = {renorm} must divide steps = {steps}")
    if problems:
        raise ArgumentError(problems)
    return opt, np.zeros((lanes, len(Info)))
