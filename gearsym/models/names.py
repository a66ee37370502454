"""Which names may appear in a model file.

Names end up as identifiers in generated Python and C, so a name is accepted
only if it is a plain ASCII identifier that is no keyword of either
language and no function or constant that the expression layer knows.
The names that the generated code itself calls or defines (the C math
library, Python builtins, ``gs_*``) are refused by
:func:`reserved_name_problems`, which the derivation applies to every
parameter, state and excitation name before any algebra.
"""

from __future__ import annotations

import keyword
import re

from gearsym.io.terminal import line_problem, shown

_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")

C_KEYWORDS = frozenset(
    """auto break case char const continue default do double else enum extern float for goto
    if inline int long register restrict return short signed sizeof static struct switch typedef
    union unsigned void volatile while _Bool _Complex _Imaginary NULL""".split()
)

# Names the symbolic and numeric layers already use for something else.
RESERVED = frozenset(
    """t tau sin cos tan exp log sqrt sinh cosh tanh asin acos atan atan2 pi E I S N O Q oo nan inf
    abs sign Mod Piecewise sinc floor ceiling Max Min fmod pow math np numpy sympy lambda deadzone step
    True False None
    Integer Float Rational Symbol Function Number
    m_e L_ref omega_ref c1""".split()
)


TITLE_MAX = 200


def title_problem(text: object, *, limit: int = TITLE_MAX) -> str | None:
    """Why ``text`` cannot be a model title, or ``None`` if it can.

    A title is shown on terminals and in generated READMEs (never in generated
    code), so it must be one line of printable characters: no control
    characters (which could rewrite a terminal), at most ``limit``
    (:data:`TITLE_MAX` for a model; a figure's title may hold more,
    :data:`gearsym.plot.style.TITLE_MAX`).
    """
    return line_problem(text, limit=limit)


def identifier_problem(name: object, *, symbol: bool = True) -> str | None:
    """Return why ``name`` cannot be used as an identifier, or ``None`` if it can.

    ``symbol=False`` is for element names, which only ever appear inside
    longer symbols (``J_p``, ``theta_p``), so the reserved words are allowed.
    """
    if not isinstance(name, str):
        return f"{shown(name)} is not a string"
    if not _IDENT.match(name):
        return (
            f"{shown(name)} is not a valid name (use a letter, then letters, digits or '_', "
            "at most 63 characters)"
        )
    if keyword.iskeyword(name) or name in C_KEYWORDS:
        return f"{name!r} is a Python or C keyword"
    if symbol and name in RESERVED:
        return f"{name!r} is reserved"
    return None


#: Identifiers the generated C and Python call or define, besides names that begin with ``_``.
#: A model-file name equal to one of these, or beginning with ``gs_`` or ``M_``, is refused.
CODE_NAMES = frozenset(
    """acos acosh asin asinh atan atan2 atanh cbrt ceil cos cosh erf erfc exp exp2 expm1 fabs floor fma fmax
    fmin fmod copysign hypot lgamma log log10 log1p log2 pow round sin sinh sqrt tan tanh tgamma trunc
    NAN INFINITY HUGE_VAL NULL abs min max range float int len math None True False""".split()
)
CODE_PREFIXES = ("gs_", "gearsym_", "M_")


def reserved_name_problems(names) -> list[str]:
    """One line for each model name that generated code could not use as a local name.

    Examples
    --------
    >>> reserved_name_problems(["ks1", "fabs", "gs_field"])
    ["the name 'fabs' is used by the generated code (a C math function or a Python builtin); choose another", \
"the name 'gs_field' begins with 'gs_', which the generated code keeps for itself; choose another"]
    """
    out = []
    for name in names:
        if name in CODE_NAMES:
            out.append(f"the name {name!r} is used by the generated code (a C math function or a Python builtin); "
                       "choose another")
        else:
            prefix = next((p for p in CODE_PREFIXES if name.startswith(p)), None)
            if prefix:
                out.append(f"the name {name!r} begins with {prefix!r}, which the generated code keeps for itself; "
                           "choose another")
    return out
