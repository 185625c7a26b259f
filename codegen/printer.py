"""Print a CasADi SX expression graph as C99 and as its pure-Python twin.

The vehicle model (``f_p`` and its Jacobian) exists once, symbolically, as a
:class:`casadi.Function` built from :class:`casadi.SX`. This module walks the
Function's straight-line algorithm (the SX instruction API) into a neutral
list of :class:`Statement` records and prints that one list twice:

* :func:`print_c` -- a C99 ``static void`` function on ``bf_real`` scalars;
* :func:`.printer_python.print_python` / :func:`.printer_python.compile_python`
  -- a pure-Python function using only builtins and :mod:`math`.

Both back ends perform the very same IEEE operations in the same order, on
the same work variables, with the same constants (printed with 17
significant digits, which round-trip exactly). Compiled as double without
FMA contraction (the x86-64 gcc/clang default; elsewhere pass
``-ffp-contract=off``) and linked against the same libm the Python
interpreter uses, the C function therefore returns results bitwise identical
to the Python one.

Calling convention (both back ends)
-----------------------------------
* One argument per CasADi input: the input's nonzeros in CasADi's order,
  i.e. column-major over the structural nonzeros (for a dense column vector
  simply index order; for a dense matrix ``in[i + nrow * j]``).
* One result per CasADi output, written DENSE in row-major order: element
  ``(i, j)`` of an ``nrow x ncol`` output is ``out[i * ncol + j]``;
  structural zeros are written as ``0``. A 3x3 Jacobian reads ``jac[3*i + j]``.
* C: outputs must not overlap inputs (outputs are written while inputs are
  still being read), and every pointer must be valid (no ``NULL``).

Operations
----------
===============  ===============================  ==============================
CasADi op        C (``math_prefix="BF_"``)        Python
===============  ===============================  ==============================
OP_ASSIGN        ``a``                            ``a``
OP_ADD           ``a + b``                        ``a + b``
OP_SUB           ``a - b``                        ``a - b``
OP_MUL           ``a * b``                        ``a * b``
OP_DIV           ``a / b``                        ``a / b``
OP_NEG           ``-a``                           ``-a``
OP_INV           ``BF_R(1.0) / a``                ``1.0 / a``
OP_SQ            ``a * a``                        ``a * a``
OP_TWICE         ``a + a``                        ``a + a``
OP_SIGN          ``a < 0 ? -1 : a > 0 ? 1 : a``   same, conditional expression
OP_SIN ...       ``BF_SIN(a)`` (COS, TAN, FABS,   ``math.sin(a)`` ..., ``abs(a)``
                 SQRT, EXP, LOG likewise)
OP_ATAN2         ``BF_ATAN2(a, b)``               ``math.atan2(a, b)``
OP_FMIN          ``BF_FMIN(a, b)``                ``b if b < a or a != a else a``
OP_FMAX          ``BF_FMAX(a, b)``                ``b if b > a or a != a else a``
OP_POW,          ``BF_POW(a, b)``                 ``math.pow(a, b)``
OP_CONSTPOW
OP_LT            ``(a < b ? 1 : 0)``              ``1.0 if a < b else 0.0``
OP_LE            ``(a <= b ? 1 : 0)``             ``1.0 if a <= b else 0.0``
OP_EQ            ``(a == b ? 1 : 0)``             ``1.0 if a == b else 0.0``
OP_NE            ``(a != b ? 1 : 0)``             ``1.0 if a != b else 0.0``
OP_NOT           ``(a == 0 ? 1 : 0)``             ``1.0 if a == 0.0 else 0.0``
OP_AND           ``(a != 0 && b != 0 ? 1 : 0)``   same, with ``and``
OP_OR            ``(a != 0 || b != 0 ? 1 : 0)``   same, with ``or``
OP_IF_ELSE_ZERO  ``(a != 0 ? b : 0)``             ``b if a != 0.0 else 0.0``
===============  ===============================  ==============================

Comparisons and logic give the real ``1`` or ``0``, as CasADi's evaluation
does, and a NaN operand compares as C and Python compare it (false, except
``!=``). ``casadi.if_else(c, x, y)`` on SX is ``if_else_zero(c, x) +
if_else_zero(!c, y)``: both branches are evaluated, so a branch that is not
taken must still be finite where it is evaluated (``if_else_zero`` returns 0
for a non-taken infinity or NaN, but a division by zero inside it raises in
the Python twin).

``OP_ATAN2(a, b)`` is ``atan2(y=a, x=b)``, as in C. ``OP_TWICE`` is printed as
``a + a`` (bitwise equal to ``2 * a``). The Python ``fmin``/``fmax`` follow
C99 for NaN (the other operand is returned) and CasADi's own evaluation for
equal operands (the first one). The one case where C and Python may differ
bitwise is the sign of ``fmin``/``fmax`` of two zeros of opposite sign: C99
leaves it unspecified, and gcc treats ``fmin`` as commutative and may swap
the operands of the libm call (clang inlines ``minsd`` instead). Any other
op raises :class:`PrintError` naming it.

Caveats of the Python twin: where C silently produces an infinity or a NaN,
Python may raise instead (``1.0 / 0.0`` raises :class:`ZeroDivisionError`,
``math.sqrt(-1.0)`` and ``math.log(0.0)`` raise :class:`ValueError`,
``math.exp(1e3)`` raises :class:`OverflowError`). On ordinary inputs the
values are identical.

The C text needs, from the including translation unit: the real type
(``bf_real``), the literal macro (``BF_R(x)``, e.g. ``((bf_real)(x))``), and
the math macros ``BF_SIN``, ``BF_COS``, ``BF_TAN``, ``BF_FABS``, ``BF_SQRT``,
``BF_ATAN2``, ``BF_EXP``, ``BF_LOG``, ``BF_FMIN``, ``BF_FMAX``, ``BF_POW``
(only those the function uses), plus ``<math.h>`` if a constant is
infinite or NaN (``INFINITY``, ``NAN``). The function is ``static``: call it
from the translation unit that includes it, or ``-Wunused-function`` fires.

Printing is deterministic: the same Function gives byte-identical text.
"""

from __future__ import annotations

import keyword
import math
import re
from dataclasses import dataclass

import casadi as ca

__all__ = [
    "PrintError",
    "Port",
    "Program",
    "Statement",
    "SUPPORTED_OPS",
    "print_c",
    "program",
    "statements",
]


class PrintError(ValueError):
    """The Function (or one of its operations) cannot be printed."""


# --------------------------------------------------------------- data model


@dataclass(frozen=True)
class Statement:
    """One step of the straight-line program, as plain data.

    Attributes
    ----------
    op : str
        ``"input"``: ``w[dst] = input[port][offset]``;
        ``"const"``: ``w[dst] = value``;
        ``"output"``: ``output[port][offset] = w[args[0]]``;
        ``"zero"``: ``output[port][offset] = 0`` (a structural zero);
        otherwise an arithmetic op of :data:`SUPPORTED_OPS`
        (``"add"``, ``"sin"``, ...): ``w[dst] = op(w[args[0]], ...)``.
    dst : int or None
        Work variable written (``None`` for ``output`` and ``zero``).
    args : tuple of int
        Work variables read, in operand order.
    value : float or None
        The constant of a ``const`` statement.
    port : int or None
        Input index (``input``) or output index (``output``, ``zero``).
    offset : int or None
        ``input``: nonzero index into the input (column-major nonzeros);
        ``output``/``zero``: dense row-major index into the output.
    """

    op: str
    dst: int | None = None
    args: tuple[int, ...] = ()
    value: float | None = None
    port: int | None = None
    offset: int | None = None


@dataclass(frozen=True)
class Port:
    """One input or output of the printed function.

    Attributes
    ----------
    name : str
        CasADi's name (``fn.name_in(i)`` / ``fn.name_out(i)``).
    ident : str
        ``name`` sanitised to an identifier valid in both C and Python.
    nrow, ncol, nnz : int
        Shape and number of structural nonzeros.
    size : int
        Length of the argument: ``nnz`` for an input, ``nrow * ncol`` for an
        output (outputs are dense).
    """

    name: str
    ident: str
    nrow: int
    ncol: int
    nnz: int
    size: int


@dataclass(frozen=True)
class Program:
    """The neutral program both back ends print.

    Attributes
    ----------
    name : str
        The CasADi Function's name.
    inputs, outputs : tuple of Port
    n_work : int
        Work variables are ``w0 .. w{n_work-1}`` (all of them written).
    statements : tuple of Statement
        CasADi's instructions in order, then the structural zeros of the
        outputs (in output order, then row-major index order).
    """

    name: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    n_work: int
    statements: tuple[Statement, ...]

    def used_ops(self) -> list[str]:
        """Arithmetic ops the program uses, sorted."""
        return sorted({s.op for s in self.statements if s.op in SUPPORTED_OPS})

    def inputs_read(self) -> set[int]:
        """Indices of the inputs that at least one statement reads."""
        return {s.port for s in self.statements if s.op == "input" and s.port is not None}


# ------------------------------------------------------------------ op table

#: CasADi op code -> (neutral name, arity).
_CASADI_OPS: dict[int, tuple[str, int]] = {
    ca.OP_ASSIGN: ("assign", 1),
    ca.OP_ADD: ("add", 2),
    ca.OP_SUB: ("sub", 2),
    ca.OP_MUL: ("mul", 2),
    ca.OP_DIV: ("div", 2),
    ca.OP_NEG: ("neg", 1),
    ca.OP_INV: ("inv", 1),
    ca.OP_SQ: ("sq", 1),
    ca.OP_TWICE: ("twice", 1),
    ca.OP_SIGN: ("sign", 1),
    ca.OP_SIN: ("sin", 1),
    ca.OP_COS: ("cos", 1),
    ca.OP_TAN: ("tan", 1),
    ca.OP_FABS: ("fabs", 1),
    ca.OP_SQRT: ("sqrt", 1),
    ca.OP_EXP: ("exp", 1),
    ca.OP_LOG: ("log", 1),
    ca.OP_ATAN2: ("atan2", 2),
    ca.OP_FMIN: ("fmin", 2),
    ca.OP_FMAX: ("fmax", 2),
    ca.OP_POW: ("pow", 2),
    ca.OP_CONSTPOW: ("pow", 2),
    ca.OP_LT: ("lt", 2),
    ca.OP_LE: ("le", 2),
    ca.OP_EQ: ("eq", 2),
    ca.OP_NE: ("ne", 2),
    ca.OP_NOT: ("not", 1),
    ca.OP_AND: ("and", 2),
    ca.OP_OR: ("or", 2),
    ca.OP_IF_ELSE_ZERO: ("if_else_zero", 2),
}

#: Neutral arithmetic op names, sorted.
SUPPORTED_OPS: tuple[str, ...] = tuple(sorted({v[0] for v in _CASADI_OPS.values()}))

#: Ops printed as a math macro / :mod:`math` call, neutral name -> macro suffix.
_MATH_CALLS: dict[str, str] = {
    "sin": "SIN",
    "cos": "COS",
    "tan": "TAN",
    "fabs": "FABS",
    "sqrt": "SQRT",
    "exp": "EXP",
    "log": "LOG",
    "atan2": "ATAN2",
    "fmin": "FMIN",
    "fmax": "FMAX",
    "pow": "POW",
}

_C_INFIX = {"add": "+", "sub": "-", "mul": "*", "div": "/"}

#: Comparisons, neutral name -> the operator of both languages; the result is
#: the real 1 or 0, as CasADi's.
_COMPARE = {"lt": "<", "le": "<=", "eq": "==", "ne": "!="}


def _op_name(code: int) -> str:
    """``OP_*`` name(s) of a CasADi op code, for error messages."""
    names = sorted(n for n in dir(ca) if n.startswith("OP_") and getattr(ca, n) == code)
    return "/".join(names) if names else f"op code {code}"


# ---------------------------------------------------------------- identifiers

_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto "
    "if inline int long register restrict return short signed sizeof static struct switch "
    "typedef union unsigned void volatile while _Bool _Complex _Imaginary bool true false "
    "NULL main".split()
)
_PY_RESERVED = frozenset([*keyword.kwlist, *keyword.softkwlist, "math", "abs", "float"])
_WORK = re.compile(r"w[0-9]+\Z")
_NOT_IDENT = re.compile(r"[^A-Za-z0-9_]")
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_COMMENT_SAFE = re.compile(r"[^A-Za-z0-9_.,:;=+\-()\[\] ]")


def _check_name(name: str) -> None:
    if not _IDENT.match(name) or name in _C_KEYWORDS or name in _PY_RESERVED:
        raise PrintError(f"function name {name!r} is not a valid C and Python identifier")


def _idents(names: list[str], taken: set[str]) -> list[str]:
    """Sanitise ``names`` to distinct identifiers valid in C and in Python."""
    out: list[str] = []
    for raw in names:
        s = _NOT_IDENT.sub("_", raw) or "arg"
        if s[0].isdigit():
            s = "_" + s
        while s in taken or s in _C_KEYWORDS or s in _PY_RESERVED or _WORK.match(s):
            s += "_"
        taken.add(s)
        out.append(s)
    return out


def _comment(text: str) -> str:
    """Text safe inside a C block comment and a Python docstring."""
    return _COMMENT_SAFE.sub("_", text)


# ------------------------------------------------------------------- lowering


def program(fn: ca.Function, name: str | None = None) -> Program:
    """Walk an SX Function's algorithm into a :class:`Program`.

    Parameters
    ----------
    fn : casadi.Function
        Built from ``casadi.SX`` expressions (``fn.is_a("SXFunction")``),
        without free variables. An MX Function must be ``fn.expand()``-ed.
    name : str, optional
        Name of the printed function; only used to keep the argument names
        distinct from it. Defaults to ``fn.name()``.

    Returns
    -------
    Program

    Raises
    ------
    PrintError
        For a non-SX Function, free variables, an unsupported op (named in
        the message) or an instruction the walker does not understand.
    """
    if not isinstance(fn, ca.Function):
        raise PrintError(f"expected a casadi.Function, got {type(fn).__name__}")
    if not fn.is_a("SXFunction"):
        raise PrintError(
            f"Function {fn.name()!r} is a {fn.class_name()}, not an SXFunction "
            "(build it from casadi.SX, or call fn.expand())"
        )
    if fn.has_free():
        raise PrintError(f"Function {fn.name()!r} has free variables {fn.free_sx()}")

    taken = {name if name is not None else fn.name()}
    in_ids = _idents([fn.name_in(i) for i in range(fn.n_in())], taken)
    out_ids = _idents([fn.name_out(i) for i in range(fn.n_out())], taken)
    inputs = tuple(
        Port(fn.name_in(i), in_ids[i], fn.size1_in(i), fn.size2_in(i), fn.nnz_in(i), fn.nnz_in(i))
        for i in range(fn.n_in())
    )
    outputs = tuple(
        Port(
            fn.name_out(i),
            out_ids[i],
            fn.size1_out(i),
            fn.size2_out(i),
            fn.nnz_out(i),
            fn.size1_out(i) * fn.size2_out(i),
        )
        for i in range(fn.n_out())
    )
    # Dense row-major index of every output nonzero (CasADi stores them column-major).
    dense: list[list[int]] = []
    for i, port in enumerate(outputs):
        rows, cols = fn.sparsity_out(i).get_triplet()
        dense.append([r * port.ncol + c for r, c in zip(rows, cols, strict=True)])

    stmts: list[Statement] = []
    written: list[set[int]] = [set() for _ in outputs]
    n_work = 0
    for k in range(fn.n_instructions()):
        code = fn.instruction_id(k)
        ins = [int(v) for v in fn.instruction_input(k)]
        outs = [int(v) for v in fn.instruction_output(k)]
        if code == ca.OP_INPUT:
            # input = [input index, nonzero index], output = [work variable]
            stmts.append(Statement("input", dst=outs[0], port=ins[0], offset=ins[1]))
        elif code == ca.OP_OUTPUT:
            # input = [work variable], output = [output index, nonzero index]
            o, nz = outs
            stmts.append(Statement("output", args=(ins[0],), port=o, offset=dense[o][nz]))
            written[o].add(dense[o][nz])
        elif code == ca.OP_CONST:
            # instruction_constant is only meaningful for OP_CONST.
            value = float(fn.instruction_constant(k))
            stmts.append(Statement("const", dst=outs[0], value=value))
        elif code in _CASADI_OPS:
            op, arity = _CASADI_OPS[code]
            if len(ins) < arity or len(outs) != 1:
                raise PrintError(f"{_op_name(code)}: unexpected instruction layout {ins} -> {outs}")
            stmts.append(Statement(op, dst=outs[0], args=tuple(ins[:arity])))
        else:
            raise PrintError(
                f"unsupported CasADi operation {_op_name(code)} in Function {fn.name()!r} "
                f"(supported: {', '.join(SUPPORTED_OPS)})"
            )
        last = stmts[-1]
        if last.dst is not None:
            n_work = max(n_work, last.dst + 1)
    for o, port in enumerate(outputs):
        for j in range(port.size):
            if j not in written[o]:
                stmts.append(Statement("zero", port=o, offset=j))
    return Program(fn.name(), inputs, outputs, n_work, tuple(stmts))


def statements(fn: ca.Function) -> list[Statement]:
    """The neutral statement list of ``fn`` (see :func:`program`)."""
    return list(program(fn).statements)


# ------------------------------------------------------------------ C printer


def _i(v: int | None) -> int:
    if v is None:  # pragma: no cover - program() always sets it
        raise PrintError("malformed statement")
    return v


def _f(v: float | None) -> float:
    if v is None:  # pragma: no cover - program() always sets it
        raise PrintError("malformed statement")
    return v


def _c_literal(value: float, literal: str) -> str:
    if math.isnan(value):
        return f"{literal}(NAN)"
    if math.isinf(value):
        return f"{literal}(INFINITY)" if value > 0 else f"(-{literal}(INFINITY))"
    s = format(value, ".17g")
    if not any(ch in s for ch in ".en"):
        s += ".0"
    return f"{literal}({s})"


def _c_expr(s: Statement, math_prefix: str, literal: str) -> str:
    a = [f"w{i}" for i in s.args]
    zero, one = f"{literal}(0.0)", f"{literal}(1.0)"
    if s.op == "assign":
        return a[0]
    if s.op in _C_INFIX:
        return f"{a[0]} {_C_INFIX[s.op]} {a[1]}"
    if s.op == "neg":
        return f"-{a[0]}"
    if s.op == "inv":
        return f"{one} / {a[0]}"
    if s.op == "sq":
        return f"{a[0]} * {a[0]}"
    if s.op == "twice":
        return f"{a[0]} + {a[0]}"
    if s.op == "sign":
        return f"({a[0]} < {zero} ? -{one} : ({a[0]} > {zero} ? {one} : {a[0]}))"
    if s.op in _MATH_CALLS:
        return f"{math_prefix}{_MATH_CALLS[s.op]}({', '.join(a)})"
    if s.op in _COMPARE:
        return f"({a[0]} {_COMPARE[s.op]} {a[1]} ? {one} : {zero})"
    if s.op == "not":
        return f"({a[0]} == {zero} ? {one} : {zero})"
    if s.op in ("and", "or"):
        joint = "&&" if s.op == "and" else "||"
        return f"({a[0]} != {zero} {joint} {a[1]} != {zero} ? {one} : {zero})"
    if s.op == "if_else_zero":
        return f"({a[0]} != {zero} ? {a[1]} : {zero})"
    raise PrintError(f"no C form for op {s.op!r}")  # pragma: no cover - table is complete


def _port_doc(p: Port, dense: bool) -> str:
    layout = "dense, row-major" if dense else "nonzeros, column-major"
    alias = "" if p.ident == p.name else f" (CasADi {_comment(p.name)})"
    return f"{p.ident}{alias}: {p.nrow}x{p.ncol}, {layout}, length {p.size}"


def print_c(
    fn: ca.Function,
    name: str,
    *,
    real: str = "bf_real",
    math_prefix: str = "BF_",
    literal: str = "BF_R",
) -> str:
    """C99 source of ``static void name(const real *in0, ..., real *out0, ...)``.

    Parameters
    ----------
    fn : casadi.Function
        An SX Function (see :func:`program`).
    name : str
        The C function's name (a valid identifier).
    real : str
        The floating type of arguments and work variables.
    math_prefix : str
        Prefix of the math macros (``BF_SIN(x)``, ``BF_ATAN2(y, x)``, ...).
    literal : str
        Macro wrapping every floating literal (``BF_R(0.5)``).

    Returns
    -------
    str
        The function definition, ending in a newline. Parameter names are
        ``fn.name_in(i)`` / ``fn.name_out(i)`` sanitised to identifiers;
        inputs are the nonzeros of each input in column-major order, outputs
        are written dense, row-major (see the module docstring).

    Raises
    ------
    PrintError
        See :func:`program`; also for an invalid ``name``.
    """
    _check_name(name)
    prog = program(fn, name)
    params = [f"const {real} *{p.ident}" for p in prog.inputs]
    params += [f"{real} *{p.ident}" for p in prog.outputs]
    lines = [f"/* {name}: CasADi Function {_comment(prog.name)}, printed by codegen.printer."]
    lines += [f" *   in  {_port_doc(p, False)}" for p in prog.inputs]
    lines += [f" *   out {_port_doc(p, True)}" for p in prog.outputs]
    lines.append(" */")
    head = f"static void {name}("
    sig = head + ", ".join(params) + ")"
    if len(sig) > 100 and params:
        sig = head + (",\n" + " " * len(head)).join(params) + ")"
    lines += [sig, "{"]
    work = [f"w{i}" for i in range(prog.n_work)]
    body: list[str] = []
    for i in range(0, len(work), 8):
        body.append(f"    {real} {', '.join(work[i : i + 8])};")
    read = prog.inputs_read()
    body += [f"    (void){p.ident};" for i, p in enumerate(prog.inputs) if i not in read]
    body += [f"    (void){p.ident};" for p in prog.outputs if p.size == 0]
    if body:
        body.append("")
    for s in prog.statements:
        if s.op == "input":
            body.append(f"    w{s.dst} = {prog.inputs[_i(s.port)].ident}[{s.offset}];")
        elif s.op == "const":
            body.append(f"    w{s.dst} = {_c_literal(_f(s.value), literal)};")
        elif s.op == "output":
            body.append(f"    {prog.outputs[_i(s.port)].ident}[{s.offset}] = w{s.args[0]};")
        elif s.op == "zero":
            body.append(f"    {prog.outputs[_i(s.port)].ident}[{s.offset}] = {literal}(0.0);")
        else:
            body.append(f"    w{s.dst} = {_c_expr(s, math_prefix, literal)};")
    lines += body
    if lines[-1] == "":
        lines.pop()
    lines.append("}")
    return "\n".join(lines) + "\n"


