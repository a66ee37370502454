"""sympy printers for the generated C and Python.

Both expand integer powers into products, print ``Mod`` as a floored modulo
(``gs_mod``), ``sinc`` through a helper that is exact at zero and a merged
square root (:class:`~gearsym.derive.display.Radical`) as one ``sqrt``, so the
two backends evaluate the same arithmetic.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.pycode import PythonCodePrinter


def _integer_power(printer, expr) -> str | None:
    base, exp = expr.args
    if not (exp.is_Integer and 1 <= abs(int(exp)) <= 12):
        return None
    n = abs(int(exp))
    b = printer.parenthesize(base, sp.printing.precedence.PRECEDENCE["Mul"] + 1)
    product = "*".join([b] * n)
    if int(exp) > 0:
        return product if n == 1 else f"({product})"
    return f"(1.0/({product}))"


class _Conventions:
    """What both printers share: products for integer powers, ``gs_mod`` and ``gs_sinc``."""

    def _print_Pow(self, expr):
        return _integer_power(self, expr) or super()._print_Pow(expr)

    def _print_Mod(self, expr):
        a, b = expr.args
        return f"gs_mod({self._print(a)}, {self._print(b)})"

    def _print_sinc(self, expr):
        return f"gs_sinc({self._print(expr.args[0])})"

    def _print_Radical(self, expr):
        return f"{self._sqrt_name}({self._print(expr.args[0])})"


class CPrinter(_Conventions, C99CodePrinter):
    """C99 with expanded integer powers and the gearsym helpers."""

    _sqrt_name = "sqrt"


class PyPrinter(_Conventions, PythonCodePrinter):
    """Python (``math`` module) with the same conventions as :class:`CPrinter`."""

    _sqrt_name = "math.sqrt"


def c_code(expr) -> str:
    return CPrinter().doprint(sp.sympify(expr)).replace("\n", " ")


def py_code(expr) -> str:
    return PyPrinter().doprint(sp.sympify(expr)).replace("\n", " ")
