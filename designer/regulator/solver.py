"""Shared pieces of the three collocation methods: the linear oracle and the Newton solver.

:func:`linear_regulator` solves the first-order terms of eq. (10) at the origin
(the methods' initial guess and an independent check); :class:`NewtonSolver`
solves the collocation equations ``g(x, p) = 0`` (CasADi's Newton rootfinder,
LAPACK Newton for large systems, IPOPT as fallback).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.sparse as sp

from ..model import Model


class RegulatorError(RuntimeError):
    """The regulator equations could not be solved (exit code 1 in the CLI)."""


def linear_regulator(model: Model) -> tuple[np.ndarray, np.ndarray]:
    """Solve the linear regulator equations at the origin.

    ``Pi S = A_p Pi + B_p Gamma``, ``C Pi = F`` with ``C = [1, 0, 0]``: the
    first-order terms of eq. (10), solved as one linear system by Kronecker
    products (independent of the collocation code).

    Returns
    -------
    Pi : ndarray, shape (3, 2N+1)
        ``d pi / d xi`` at 0.
    Gamma : ndarray, shape (1, 2N+1)
        ``d alpha_q / d xi`` at 0.
    """
    A, B, S, F = model.A_p, model.B_p, model.S, model.F
    n = S.shape[0]
    I3, In = np.eye(3), np.eye(n)
    C = np.array([[1.0, 0.0, 0.0]])
    # vec(Pi S) = (S^T kron I3) vec(Pi); vec(A Pi) = (In kron A) vec(Pi)
    top = np.hstack([np.kron(S.T, I3) - np.kron(In, A), -np.kron(In, B)])
    bot = np.hstack([np.kron(In, C), np.zeros((n, n))])
    M = np.vstack([top, bot])
    rhs = np.concatenate([np.zeros(3 * n), F])
    sol = scipy.linalg.solve(M, rhs)
    Pi = sol[: 3 * n].reshape(n, 3).T
    Gamma = sol[3 * n :].reshape(1, n)
    return Pi, Gamma


def _dense(M: ca.DM) -> np.ndarray:
    """A sparse CasADi ``DM`` as a dense array, through its compressed columns
    (``DM.full()`` walks every element and is slow for large Jacobians)."""
    colind, row = M.sparsity().get_ccs()
    c = sp.csc_matrix((np.asarray(M.nonzeros(), dtype=float), row, colind), shape=M.shape)
    return np.asarray(c.toarray())


class NewtonSolver:
    """Solve ``g(x, p) = 0`` by CasADi's Newton rootfinder, IPOPT as fallback.

    The rootfinder (and, on first need, the IPOPT fallback) is built once and
    reused for every parameter value. The Jacobian is CasADi's exact sparse
    Jacobian. ``stats`` collects the solver used and its iteration counts.
    """

    SMALL = 1500  # unknowns above which the LAPACK Newton is used

    def __init__(self, x: ca.SX, p: ca.SX, g: ca.SX, tol: float, stats: dict[str, Any],
                 max_iter: int = 60, small: int | None = None) -> None:
        self._sym = (x, p, g)
        if small is not None:
            self.SMALL = small
        self.tol = tol
        self.stats = stats
        self.fun = ca.Function("g", [x, p], [g])
        opts = {"abstol": tol, "abstolStep": 1e-15, "max_iter": max_iter, "error_on_fail": True,
                "print_iteration": False}
        self._opts = opts
        self._rf: ca.Function | None = None
        self._ipopt: ca.Function | None = None
        self._jac: ca.Function | None = None

    def residual(self, sol: np.ndarray, p0: np.ndarray) -> float:
        """Max-norm of ``g`` at ``sol``."""
        return float(np.max(np.abs(np.array(self.fun(sol, p0)).ravel())))

    def __call__(self, x0: np.ndarray, p0: np.ndarray) -> np.ndarray:
        if x0.size > self.SMALL:
            try:
                return self._large(x0, p0)
            except (RuntimeError, np.linalg.LinAlgError):
                return self._fallback(x0, p0)
        try:
            if self._rf is None:
                self._rf = ca.rootfinder("rf", "newton", self.fun, self._opts)
            sol = np.array(self._rf(x0, p0)).ravel()
            it = int(self._rf.stats().get("iter_count", 0))
            if np.all(np.isfinite(sol)) and self.residual(sol, p0) <= 10 * self.tol:
                self.stats["newton_iterations"] = self.stats.get("newton_iterations", 0) + it
                self.stats.setdefault("solver", "newton")
                return sol
        except RuntimeError:
            pass
        return self._fallback(x0, p0)

    def _large(self, x0: np.ndarray, p0: np.ndarray) -> np.ndarray:
        """Newton with CasADi's exact sparse Jacobian and LAPACK solves.

        CasADi's built-in sparse LU fills in badly on 4-D and 6-D tensor
        grids, where every node couples to whole grid lines; a dense LAPACK
        factorisation is faster there.
        """
        if self._jac is None:
            xs, ps, gs = self._sym
            self._jac = ca.Function("g_jacobian", [xs, ps], [ca.jacobian(gs, xs)])
        x = np.array(x0, dtype=float)
        for it in range(1, 41):
            gv = np.array(self.fun(x, p0)).ravel()
            if np.max(np.abs(gv)) <= self.tol:
                self.stats["newton_iterations"] = self.stats.get("newton_iterations", 0) + it - 1
                self.stats.setdefault("solver", "newton")
                return x
            J = _dense(ca.DM(self._jac(x, p0)))
            x = np.asarray(x - np.linalg.solve(J, gv), dtype=float)
            if not np.all(np.isfinite(x)):
                break
        raise RuntimeError("newton did not converge")

    def _fallback(self, x0: np.ndarray, p0: np.ndarray) -> np.ndarray:
        self.stats["solver"] = "ipopt"
        self.stats["ipopt_calls"] = self.stats.get("ipopt_calls", 0) + 1
        if self._ipopt is None:
            x, p, g = self._sym
            nlp = {"x": x, "p": p, "f": 0.5 * ca.sumsqr(g), "g": g}
            self._ipopt = ca.nlpsol("fallback", "ipopt", nlp, {
                "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.tol": 1e-14, "ipopt.constr_viol_tol": self.tol, "ipopt.max_iter": 500,
            })
        out = self._ipopt(x0=x0, p=p0, lbg=0.0, ubg=0.0)
        sol = np.array(out["x"]).ravel()
        res = self.residual(sol, p0) if np.all(np.isfinite(sol)) else float("inf")
        if res > 1e3 * self.tol:
            raise RegulatorError(
                f"regulator equations did not converge (Newton and IPOPT; residual {res:.2e})"
            )
        return sol
