"""The pure-Python twin of :func:`.printer.print_c`: the same statements, the same order.

* :func:`print_python` -- the source of ``def name(in0, in1, ...)``;
* :func:`compile_python` -- that source executed in a namespace holding only
  :mod:`math`, the function returned.

Bit-identical to the C in double when the C is built without contraction
(``-ffp-contract=off``): each statement is one IEEE operation or one libm call.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, cast

import casadi as ca

from .printer import (
    _C_INFIX,
    _COMPARE,
    PrintError,
    Statement,
    _check_name,
    _comment,
    _f,
    _i,
    _port_doc,
    program,
)

_PY_CALLS = {
    "sin": "math.sin({0})",
    "cos": "math.cos({0})",
    "tan": "math.tan({0})",
    "fabs": "abs({0})",
    "sqrt": "math.sqrt({0})",
    "exp": "math.exp({0})",
    "log": "math.log({0})",
    "atan2": "math.atan2({0}, {1})",
    "fmin": "{1} if {1} < {0} or {0} != {0} else {0}",
    "fmax": "{1} if {1} > {0} or {0} != {0} else {0}",
    "pow": "math.pow({0}, {1})",
}


def _py_literal(value: float) -> str:
    if math.isnan(value):
        return "math.nan"
    if math.isinf(value):
        return "math.inf" if value > 0 else "-math.inf"
    s = format(value, ".17g")
    if not any(ch in s for ch in ".en"):
        s += ".0"
    return s


def _py_expr(s: Statement) -> str:
    a = [f"w{i}" for i in s.args]
    if s.op == "assign":
        return a[0]
    if s.op in _C_INFIX:
        return f"{a[0]} {_C_INFIX[s.op]} {a[1]}"
    if s.op == "neg":
        return f"-{a[0]}"
    if s.op == "inv":
        return f"1.0 / {a[0]}"
    if s.op == "sq":
        return f"{a[0]} * {a[0]}"
    if s.op == "twice":
        return f"{a[0]} + {a[0]}"
    if s.op == "sign":
        return f"-1.0 if {a[0]} < 0.0 else (1.0 if {a[0]} > 0.0 else {a[0]})"
    if s.op in _PY_CALLS:
        return _PY_CALLS[s.op].format(*a)
    if s.op in _COMPARE:
        return f"1.0 if {a[0]} {_COMPARE[s.op]} {a[1]} else 0.0"
    if s.op == "not":
        return f"1.0 if {a[0]} == 0.0 else 0.0"
    if s.op in ("and", "or"):
        return f"1.0 if {a[0]} != 0.0 {s.op} {a[1]} != 0.0 else 0.0"
    if s.op == "if_else_zero":
        return f"{a[1]} if {a[0]} != 0.0 else 0.0"
    raise PrintError(f"no Python form for op {s.op!r}")  # pragma: no cover


def print_python(fn: ca.Function, name: str) -> str:
    """Source of the pure-Python twin ``def name(in0, in1, ...)`` of :func:`print_c`.

    The function takes one sequence per CasADi input (its nonzeros,
    column-major, converted with ``float``), performs the same operations in
    the same order as the C function, and returns a tuple with one flat
    row-major ``list`` of floats per output (structural zeros ``0.0``). It
    uses only builtins and the :mod:`math` module, which must be bound to
    the name ``math`` where the source is executed.

    Raises
    ------
    PrintError
        See :func:`program`; also for an invalid ``name``.
    """
    _check_name(name)
    prog = program(fn, name)
    args = ", ".join(p.ident for p in prog.inputs)
    lines = [f"def {name}({args}):"]
    lines.append(f'    """CasADi Function {_comment(prog.name)}, printed by codegen.printer.')
    lines.append("")
    lines += [f"    in  {_port_doc(p, False)}" for p in prog.inputs]
    lines += [f"    out {_port_doc(p, True)}" for p in prog.outputs]
    lines.append('    """')
    for p in prog.outputs:
        lines.append(f"    {p.ident} = [0.0] * {p.size}")
    for s in prog.statements:
        if s.op == "input":
            lines.append(f"    w{s.dst} = float({prog.inputs[_i(s.port)].ident}[{s.offset}])")
        elif s.op == "const":
            lines.append(f"    w{s.dst} = {_py_literal(_f(s.value))}")
        elif s.op == "output":
            lines.append(f"    {prog.outputs[_i(s.port)].ident}[{s.offset}] = w{s.args[0]}")
        elif s.op == "zero":
            continue  # the list starts as zeros
        else:
            lines.append(f"    w{s.dst} = {_py_expr(s)}")
    outs = ", ".join(p.ident for p in prog.outputs)
    lines.append(f"    return ({outs}{',' if len(prog.outputs) == 1 else ''})")
    return "\n".join(lines) + "\n"


def compile_python(fn: ca.Function, name: str) -> Callable[..., tuple[list[float], ...]]:
    """Exec :func:`print_python`'s source in a fresh namespace; return the function.

    The namespace holds only :mod:`math` (and the builtins). The source is
    kept as the function's ``__source__`` attribute.
    """
    source = print_python(fn, name)
    namespace: dict[str, Any] = {"math": math}
    code = compile(source, f"<codegen.printer:{name}>", "exec")
    exec(code, namespace)  # our own generated source, nothing else
    func = namespace[name]
    func.__source__ = source
    return cast(Callable[..., tuple[list[float], ...]], func)
