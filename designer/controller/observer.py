"""The vehicle observer (11a), printed once from the design model, in C and in Python.

The generated controller (``_vehicle_observer.c.jinja`` in the templates) and
the simulation core's ``simple`` baseline run ``bf_observer1_step``; the
Python reference and the Python ``simple`` run :func:`observer1_step` here,
the same operations in the same order, so the double C equals it bitwise.
``f_p`` and its Jacobian come from :func:`bottomfollow.designer.model.fp_function`,
printed by :mod:`bottomfollow.codegen.printer` to C (:func:`fp_jac_source`) and
to Python (:data:`fp_jac`); nothing here restates the model.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import cache

from ...codegen.printer import print_c
from ...codegen.printer_python import compile_python
from ..model import fp_function

#: Name of the printed function (C and Python).
FP_JAC_NAME = "bf_fp_jac"


@cache
def fp_jac_source() -> str:
    """The C of ``bf_fp_jac(x, q, p, f, jac)``: f_p of eq. (7) and its row-major Jacobian."""
    return print_c(fp_function(), FP_JAC_NAME)


@cache
def _fp_jac() -> Callable[..., tuple[list[float], ...]]:
    return compile_python(fp_function(), FP_JAC_NAME)


def fp_jac(x: Sequence[float], q: float, p: Sequence[float]) -> tuple[list[float], list[float]]:
    """``f_p(x, q)`` (3) and its Jacobian (9, row-major), as ``bf_fp_jac`` in C.

    ``x = [z (m), w (m/s), theta (rad)]``, ``q`` (rad/s), ``p`` as
    :data:`bottomfollow.designer.model.FP_PARAMETERS`.
    """
    f, jac = _fp_jac()(x, [q], p)
    return f, jac


def solve3(A: list[list[float]], b: list[float]) -> list[float] | None:
    """``A x = b`` by Gaussian elimination with partial pivoting, as ``bf_solve3`` in C.

    Returns ``None`` if a pivot is zero or not finite (the Newton step is then skipped).
    """
    M = [A[0][:] + [b[0]], A[1][:] + [b[1]], A[2][:] + [b[2]]]
    for col in range(3):
        piv = col
        best = abs(M[col][col])
        for row in range(col + 1, 3):
            a = abs(M[row][col])
            if a > best:
                best = a
                piv = row
        if not (best > 0.0 and math.isfinite(best)):
            return None
        if piv != col:
            M[col], M[piv] = M[piv], M[col]
        p = M[col][col]
        for row in range(col + 1, 3):
            fac = M[row][col] / p
            for k in range(col, 4):
                M[row][k] = M[row][k] - fac * M[col][k]
    x = [0.0, 0.0, 0.0]
    for row in (2, 1, 0):
        acc = M[row][3]
        for k in range(row + 1, 3):
            acc = acc - M[row][k] * x[k]
        x[row] = acc / M[row][row]
    return x


def observer1_step(eta: Sequence[float], q_prev: float, zc: float, gate: float,
                   l1: Sequence[float], fp_p: Sequence[float], dt: float, newton_steps: int,
                   theta_est_max: float) -> list[float]:
    """One backward-Euler step of eq. (11a) by Newton, as ``bf_observer1_step`` in C.

    Solves ``G(e) = e - eta - dt (f_p(e, q_prev) - gate l1 (zc - e_z)) = 0`` by
    ``newton_steps`` Newton steps from ``e = eta`` with the exact Jacobian; the
    pitch estimate is clamped to ``+/- theta_est_max`` (rad) after each step.

    Parameters
    ----------
    eta : sequence of 3 floats
        Previous estimate ``[eta_z (m), eta_w (m/s), eta_theta (rad)]``.
    q_prev : float
        Pitch-rate command of the last period (rad/s).
    zc : float
        Depth channel ``depth + h_d`` (m), in the frame of ``eta``.
    gate : float
        1 with a valid depth, 0 to run open loop.
    l1 : sequence of 3 floats
        ``L1[:, 0]`` of eq. (11a).
    fp_p : sequence of 4 floats
        :data:`bottomfollow.designer.model.FP_PARAMETERS`.
    dt : float
        Control period (s).
    newton_steps : int
        Newton steps per period.
    theta_est_max : float
        Bound of the pitch estimate (rad).

    Returns
    -------
    list of 3 floats
        The new estimate.
    """
    l1e = [gate * l1[0], gate * l1[1], gate * l1[2]]
    e = [float(v) for v in eta]
    for _ in range(newton_steps):
        f, jf = fp_jac(e, q_prev, fp_p)
        innov = gate * (zc - e[0])
        G = [(e[i] - eta[i]) - dt * (f[i] - l1e[i] * innov) for i in range(3)]
        A = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        for i in range(3):
            for j in range(3):
                jij = jf[3 * i + j] + l1e[i] if j == 0 else jf[3 * i + j]
                A[i][j] = (1.0 if i == j else 0.0) - dt * jij
        d = solve3(A, G)
        if d is None:
            break
        e = [e[0] - d[0], e[1] - d[1], e[2] - d[2]]
        if e[2] > theta_est_max:
            e[2] = theta_est_max
        elif e[2] < -theta_est_max:
            e[2] = -theta_est_max
    return e
