"""The trajectory optimisation behind ``bottomfollow bound``: model, integrator, NLP.

The vehicle is the simulator's vertical-plane plant (eqs. 1, 2b, 18) with the survey
speed held exactly (:func:`..model.vertical.held_speed_plant`): state
``s = [z, w, theta, q]``, input the pitch-rate reference ``q_ref``, ``x = x_0 + V_d t``.
A plan is direct multiple shooting over ``n`` intervals of ``h`` seconds, ``q_ref``
constant in each, the state at each node a decision variable, the interval's end state
given by ``n_sub`` RK4 steps (SX), and the limits of the configuration:

* ``|q_ref| <= limits.q_max`` (the pitch-rate reference's saturation),
* ``|theta| <= limits.theta_max_deg`` at every node (the pitch envelope),
* ``|u_ref| <= limits.u_max`` at every node, ``u_ref`` the surge reference that holds
  the speed (the surge-speed saturation).

The objective is ``int e^2 dt`` with ``e = z_s(x(t)) - h_d - z(t)`` (the metrics'
error, ``docs/interfaces.md``) by the trapezoidal rule on the nodes, the seabed depth at
the nodes a parameter of the NLP, so one solver serves every window and seabed
(:func:`plan_solver` caches it per process). IPOPT solves it with exact Hessians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from ..config import Config
from ..model.vertical import fp_parameters, held_speed_plant

#: IPOPT's statuses of a converged solve; anything else is a failed computation.
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

#: IPOPT's options: quiet, tolerance on the scaled KKT conditions (-), iteration cap.
IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-8,
    "ipopt.max_iter": 500}

#: The receding horizon's: warm-started from the previous plan and its multipliers (half
#: the iterations), tolerance 1e-6 (the figures move by about 2e-4 m from 1e-8).
IPOPT_WARM_OPTIONS: dict[str, Any] = {
    **IPOPT_OPTIONS, "ipopt.tol": 1e-6, "ipopt.warm_start_init_point": "yes",
    "ipopt.mu_init": 1e-6, "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-9, "ipopt.warm_start_slack_bound_push": 1e-9,
    "ipopt.warm_start_bound_frac": 1e-9, "ipopt.warm_start_slack_bound_frac": 1e-9}


class BoundError(RuntimeError):
    """The trajectory optimisation failed (a solve that did not converge): exit 1."""


@dataclass(frozen=True)
class Vehicle:
    """The numbers of the optimisation, read once from a :class:`Config` (hashable, for
    the solver cache).

    Attributes
    ----------
    p : tuple of float
        :data:`..model.vertical.FP_PARAMETERS` (``V_d`` m/s, ``Z_w/m_w`` 1/s,
        ``Z_ww/m_w`` 1/m, ``m_u/m_w``).
    lambda_u, lambda_q : float
        Autopilot bandwidths of eq. (18) (1/s).
    h_d : float
        Desired altitude (m).
    q_max, u_max : float
        Saturations of ``q_ref`` (rad/s) and ``u_ref`` (m/s).
    theta_max : float
        Pitch envelope (rad).
    """

    p: tuple[float, ...]
    lambda_u: float
    lambda_q: float
    h_d: float
    q_max: float
    u_max: float
    theta_max: float

    @classmethod
    def from_config(cls, cfg: Config) -> Vehicle:
        """The optimisation's vehicle and limits of ``cfg``."""
        return cls(tuple(fp_parameters(cfg)), float(cfg.autopilot.lambda_u),
                   float(cfg.autopilot.lambda_q), float(cfg.mission.h_d),
                   float(cfg.limits.q_max), float(cfg.limits.u_max),
                   math.radians(cfg.limits.theta_max_deg))

    @property
    def V_d(self) -> float:
        """Survey speed (m/s)."""
        return self.p[0]


def _rk4(v: Vehicle, h: float, n_sub: int) -> tuple[ca.Function, ca.Function, ca.Function]:
    """``(s, q_ref) -> s(t + h)`` by ``n_sub`` RK4 steps, ``(s, q_ref) -> u_ref``, and
    ``(s, q_ref) ->`` the pitch after each inner step but the last (for the envelope)."""
    s = ca.SX.sym("s", 4)
    q_ref = ca.SX.sym("q_ref")
    s_dot, u_ref = held_speed_plant(s, q_ref, ca.DM(v.p), v.lambda_u, v.lambda_q)
    f = ca.Function("f", [s, q_ref], [s_dot])
    dt = h / n_sub
    y = s
    inner = []
    for i in range(n_sub):
        k1 = f(y, q_ref)
        k2 = f(y + 0.5 * dt * k1, q_ref)
        k3 = f(y + 0.5 * dt * k2, q_ref)
        k4 = f(y + dt * k3, q_ref)
        y = y + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if i < n_sub - 1:
            inner.append(y[2])
    return (ca.Function("step", [s, q_ref], [y]),
            ca.Function("u_ref", [s, q_ref], [u_ref]),
            ca.Function("theta_inner", [s, q_ref], [ca.vertcat(*inner)]))


@lru_cache(maxsize=16)
def stepper(v: Vehicle, h: float, n_sub: int) -> ca.Function:
    """The RK4 map ``(S, Q) -> S(t + h)`` of :func:`_rk4`, over columns (one per state)."""
    return _rk4(v, h, n_sub)[0]


@dataclass(frozen=True)
class Plan:
    """A multiple-shooting NLP of ``n`` intervals and its constant bounds.

    The decision vector is ``[vec(S), Q]``: ``S`` the ``4 x (n + 1)`` node states
    (column-major), ``Q`` the ``n`` pitch-rate references; the parameter is the seabed
    depth at the ``n + 1`` nodes (m).
    """

    solver: ca.Function
    n: int
    h: float
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray

    def solve(self, zs: np.ndarray, guess: np.ndarray, s0: np.ndarray | None, where: str,
              lam: tuple[np.ndarray, np.ndarray] | None = None
              ) -> tuple[np.ndarray, np.ndarray, str, int, tuple[np.ndarray, np.ndarray]]:
        """Solve for the seabed ``zs`` at the nodes from ``guess`` (a decision vector).

        ``s0``: the state at the first node (``None``: free, within the limits);
        ``lam``: multipliers ``(lam_x, lam_g)`` to start from (a warm solver).

        Returns
        -------
        S : ndarray, shape (n + 1, 4)
            Node states.
        Q : ndarray, shape (n,)
            ``q_ref`` on each interval (rad/s).
        status : str
            IPOPT's return status (one of :data:`CONVERGED`).
        iterations : int
        lam : tuple of ndarray
            The solution's multipliers ``(lam_x, lam_g)``.

        Raises
        ------
        BoundError
            IPOPT did not converge; the message names ``where``.
        """
        lbx, ubx = self.lbx, self.ubx
        if s0 is not None:
            lbx, ubx = lbx.copy(), ubx.copy()
            lbx[:4] = s0
            ubx[:4] = s0
        kw = {} if lam is None else {"lam_x0": lam[0], "lam_g0": lam[1]}
        r = self.solver(x0=guess, p=zs, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg, **kw)
        st = self.solver.stats()
        status = str(st.get("return_status", "unknown"))
        sol = np.asarray(r["x"], dtype=float).ravel()
        if status not in CONVERGED or not np.all(np.isfinite(sol)):
            raise BoundError(f"the trajectory optimisation did not converge {where}: IPOPT "
                             f"{status} after {st.get('iter_count', '?')} iterations")
        n = self.n
        lam_out = (np.asarray(r["lam_x"], dtype=float).ravel(),
                   np.asarray(r["lam_g"], dtype=float).ravel())
        return (sol[:4 * (n + 1)].reshape(n + 1, 4), sol[4 * (n + 1):], status,
                int(st.get("iter_count", 0)), lam_out)

    def shift(self, S: np.ndarray, Q: np.ndarray, lam: tuple[np.ndarray, np.ndarray],
              m: int, s: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """The plan ``m`` intervals later, from the state ``s`` reached: the guess and the
        multipliers of the next solve (the last interval repeated at the end)."""
        n = self.n

        def tail(a: np.ndarray) -> np.ndarray:
            return np.concatenate([a[m:], np.repeat(a[-1:], m, axis=0)])

        S_next = tail(S)
        S_next[0] = s
        lx, lg = lam
        lx_next = np.concatenate([tail(lx[:4 * (n + 1)].reshape(n + 1, 4)).ravel(),
                                  tail(lx[4 * (n + 1):])])
        inner = lg[5 * n:].reshape(n, (lg.size - 5 * n) // n)
        lg_next = np.concatenate([tail(lg[:4 * n].reshape(n, 4)).ravel(), tail(lg[4 * n:5 * n]),
                                  tail(inner).ravel()])
        return self.pack(S_next, tail(Q)), (lx_next, lg_next)

    def guess(self, zs: np.ndarray, h_d: float) -> np.ndarray:
        """A first guess: the target depth ``zs - h_d`` at every node, level, at rest."""
        S = np.zeros((self.n + 1, 4))
        S[:, 0] = zs - h_d
        return np.concatenate([S.ravel(), np.zeros(self.n)])

    @staticmethod
    def pack(S: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """The decision vector of node states ``S`` (n + 1, 4) and references ``Q`` (n)."""
        return np.concatenate([np.asarray(S, dtype=float).ravel(), np.asarray(Q, dtype=float)])


@lru_cache(maxsize=8)
def plan_solver(v: Vehicle, n: int, h: float, n_sub: int, warm: bool = False) -> Plan:
    """The NLP of ``n`` intervals of ``h`` s (``n_sub`` RK4 steps each), built once per
    process and key (building the SX Hessian takes seconds for thousands of intervals);
    ``warm``: IPOPT warm-started (:data:`IPOPT_WARM_OPTIONS`)."""
    step, u_fun, th_fun = _rk4(v, h, n_sub)
    S = ca.SX.sym("S", 4, n + 1)
    Q = ca.SX.sym("Q", n)
    zs = ca.SX.sym("zs", n + 1)
    dyn = step.map(n)(S[:, :n], Q.T) - S[:, 1:]
    g = [ca.vec(dyn), u_fun.map(n)(S[:, :n], Q.T).T]
    if n_sub > 1:  # the envelope also between the nodes, after every inner RK4 step
        g.append(ca.vec(th_fun.map(n)(S[:, :n], Q.T)))
    w = np.full(n + 1, h)
    w[0] = w[-1] = 0.5 * h
    e = zs - v.h_d - S[0, :].T
    nlp = {"x": ca.vertcat(ca.vec(S), Q), "p": zs, "f": ca.sum1(w * e ** 2),
           "g": ca.vertcat(*g)}
    solver = ca.nlpsol("bound_plan", "ipopt", nlp, IPOPT_WARM_OPTIONS if warm else IPOPT_OPTIONS)
    inf = np.inf
    lb_s = np.tile([-inf, -inf, -v.theta_max, -inf], n + 1)
    lbx = np.concatenate([lb_s, np.full(n, -v.q_max)])
    ubx = -lbx
    n_in = n * (n_sub - 1)
    lbg = np.concatenate([np.zeros(4 * n), np.full(n, -v.u_max), np.full(n_in, -v.theta_max)])
    ubg = np.concatenate([np.zeros(4 * n), np.full(n, v.u_max), np.full(n_in, v.theta_max)])
    return Plan(solver, n, h, lbx, ubx, lbg, ubg)
