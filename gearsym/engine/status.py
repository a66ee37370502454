"""How an integration ended: the integrators' status codes and their errors.

The codes, their names and the ``opt[]``/``info[]`` slots are defined once, in
:mod:`gearsym.abi`; the names here are that definition's values, for the
engine and its tests. Both backends return one of these codes;
:func:`raise_for` turns every code but :data:`OK` into an
:class:`~gearsym.errors.IntegrationError` that names the reason, and where
known the surface, time and state.
"""

from __future__ import annotations

from gearsym.abi import STATUS_NAMES as NAMES
from gearsym.abi import Info, Opt, Status
from gearsym.errors import IntegrationError

OK, DIVERGED, NO_MEMORY, UNDERFLOW = Status.OK, Status.DIVERGED, Status.NO_MEMORY, Status.UNDERFLOW
SLIDING, CHATTER, STALLED, BAD_ARGUMENTS = Status.SLIDING, Status.CHATTER, Status.STALLED, Status.BAD_ARGUMENTS

# opt[] and info[] of the integrators
OPT_MODE, OPT_SALTATION, OPT_RTOL, OPT_ATOL = Opt.MODE, Opt.SALTATION, Opt.RTOL, Opt.ATOL
OPT_EVENTS_PER_STEP, OPT_GRAZING, OPT_PLAIN, OPT_RENORM = Opt.EVENTS_PER_STEP, Opt.GRAZING, Opt.PLAIN, Opt.RENORM
OPT_RECORD_EVERY = Opt.RECORD_EVERY
N_OPT = len(Opt)
INFO_STATUS, INFO_EVENTS, INFO_EVALS, INFO_STEPS = Info.STATUS, Info.EVENTS, Info.EVALS, Info.STEPS
INFO_SURFACE, INFO_TIME, INFO_GRAZING, INFO_LOGGED, INFO_GLIDED = (Info.SURFACE, Info.TIME, Info.GRAZING, Info.LOGGED,
                                                                   Info.GLIDED)
N_INFO = len(Info)


def raise_for(status: int, *, t1: float, time: float, surface: int, state, surfaces: tuple[str, ...],
              budget: int) -> None:
    """Raise the :class:`IntegrationError` of a failed run (nothing for :data:`OK`)."""
    if status == OK:
        return
    name = surfaces[surface] if 0 <= surface < len(surfaces) else None
    where = f"{name} " if name else ""
    text = ", ".join(f"{v:.10g}" for v in state)
    messages = {
        DIVERGED: f"the integration diverged near t = {time:.10g} (the state left the finite numbers)",
        NO_MEMORY: "the integrator could not allocate its work arrays",
        UNDERFLOW: f"the adaptive step size underflowed at t = {time:.10g}, before t = {t1:.10g}",
        SLIDING: f"the motion slides along the switching surface {where}at t = {time:.10g} (state {text}): "
                 "both sides' fields point into the surface, and sliding (Filippov) motion is not supported",
        CHATTER: f"more than {budget} crossings of {where}in one step near t = {time:.10g} (state {text}): "
                 "the events accumulate (chattering)",
        STALLED: f"time stopped advancing at t = {time:.10g} on the switching surface {where}(state {text})",
        BAD_ARGUMENTS: "the integrator refused its arguments (a gearsym bug worth reporting)",
    }
    raise IntegrationError(messages.get(status, f"the integrator ended with the unknown status {status}"),
                           status=NAMES.get(status, str(status)), surface=name, time=time, state=state)
