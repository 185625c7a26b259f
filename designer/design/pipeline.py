"""The design pipeline of Algorithm 1 (off-line part), stage by stage.

``run_design(cfg)`` builds the model, the gains, solves the regulator
equations, measures their residuals, runs the stability analysis and returns
a :class:`Design`; ``Design.to_json()`` is ``design.json``
(``docs/interfaces.md``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from .. import regulator, strictjson
from ..config import CollocationMethod, Config
from ..instruments import from_config, history_length
from ..model import Model, build_model
from ..regulator import RegulatorTable
from .clearance import clearance_params, clearance_summary
from .gains import GainSet, design_gains
from .range_observer import echo_loop_margins
from .stability import Stability, UnstableDesignError, analyse, verdict

Progress = Callable[[str], None]


@dataclass
class Design:
    """Everything the off-line design produces."""

    cfg: Config
    model: Model
    gains: GainSet
    table: RegulatorTable
    stability: Stability
    residuals: dict[str, Any]
    timing: dict[str, float] = field(default_factory=dict)
    echo_loop: dict[str, Any] = field(default_factory=dict)
    clearance: dict[str, Any] = field(default_factory=dict)

    def q_r_osc(self, xi_osc: np.ndarray) -> np.ndarray:
        """``alpha_q - K pi`` over the oscillating coordinates (rad/s); ``eta1 = 0``."""
        vals, _ = self.table.evaluate(self.table.clamp(xi_osc))
        pz = np.atleast_2d(xi_osc) @ self.model.F[1:]
        pi = np.stack([pz, vals[:, 0], vals[:, 1]], axis=1)
        return vals[:, 2] - pi @ self.gains.K

    def verdict(self) -> dict[str, Any]:
        """The stability verdict of the design's own analysis (:func:`.stability.verdict`)."""
        return verdict(self.cfg, self.stability, self.gains.eig_A_K(), self.gains.eig_A_L())

    def require_stable(self) -> None:
        """Raise :class:`UnstableDesignError` (one line) unless :meth:`verdict` is stable."""
        v = self.verdict()
        if not v["stable"]:
            raise UnstableDesignError(
                f"design '{self.cfg.name}' is unstable by its own analysis: "
                + "; ".join(v["reasons"])
                + " (raise autopilot.lambda_u/lambda_q, or pass --allow-unstable)")

    def to_json(self) -> dict[str, Any]:
        """``design.json`` content (plain data, deterministic order, strict JSON: a
        non-finite number is ``None``)."""
        t = self.table
        reg = {
            "method": t.method.value,
            "n_points": t.n_points,
            "residual_collocation": self.residuals["collocation"],
            "residual_test": self.residuals["test"],
            "residual_all_nodes": self.residuals["all_nodes"],
            "n_test": self.residuals["n_test"],
            "test_seed": self.residuals["seed"],
            "box_half_width": t.half_width,
            "box_axis_half_widths": (t.half_width * regulator.box_shape(t.N)).tolist(),
            "solver": t.info.get("solver", "newton"),
            "newton_iterations": t.info.get("newton_iterations", 0),
            "ipopt_calls": t.info.get("ipopt_calls", 0),
            "continuation_steps": t.info.get("continuation_steps", 0),
            "jacobian_at_0_vs_linear": self.residuals["jacobian_vs_linear"],
            "table_values": int(np.asarray(t.data["values"]).size),
        }
        if t.method is CollocationMethod.ORBIT:
            reg["orbit"] = {
                "radius": t.radius,
                "n_radial": len(t.data["r_nodes"]),
                "n_phase": len(t.data["s_nodes"]),
            }
        st = self.stability
        doc: dict[str, Any] = strictjson.clean({
            "config": self.cfg.to_dict(),
            "gains": {
                "K": self.gains.K.tolist(),
                "L1": self.gains.L1.tolist(),
                "L2": self.gains.L2.tolist(),
                "source": self.gains.source,
            },
            "eig_A_K": _pairs(self.gains.eig_A_K()),
            "eig_A_L": _pairs(self.gains.eig_A_L()),
            "model": {
                "A_p": self.model.A_p.tolist(),
                "B_p": self.model.B_p.ravel().tolist(),
                "S": self.model.S.tolist(),
                "omega_rad_s": self.model.omega.tolist(),
            },
            "regulator": reg,
            "stability": {**st.summary(), "verdict": self.verdict(),
                          "echo_loop": self.echo_loop},
            "safety": {"clearance": clearance_summary(
                self.clearance or clearance_params(self.cfg, self.cfg.sampling.dt_control))},
            "timing_s": {k: round(v, 6) for k, v in self.timing.items()},
        })
        return doc


def _pairs(eigs: np.ndarray) -> list[list[float]]:
    return [[float(e.real), float(e.imag)] for e in eigs]


def measure_residuals(cfg: Config, model: Model, table: RegulatorTable) -> dict[str, Any]:
    """Residuals of eq. (10) on the table's interpolant.

    ``collocation``: the equations as imposed at the collocation points (for
    ORBIT, (10b) is replaced at the two ends of each half-period by the
    continuity conditions, which are included). ``all_nodes``: every row of
    (10) at every node, element ends included. ``test``: every row at
    ``n_test`` seeded random points of the box.
    """
    pts = table.collocation_points()
    res = regulator.residual(cfg, model, table, pts)
    all_nodes = float(np.max(res))
    if table.method is CollocationMethod.ORBIT:
        m1 = len(table.data["s_nodes"])
        inner = res.reshape(-1, m1)[:, 1:-1]
        ends = _orbit_end_residual(cfg, model, table)
        coll = float(max(np.max(inner), ends))
    else:
        coll = all_nodes
    n_test, seed = cfg.collocation.n_test, cfg.collocation.seed
    test = float(np.max(regulator.residual(
        cfg, model, table, regulator.test_points(cfg, table, n_test, seed))))
    Pi, Gam = regulator.linear_regulator(model)
    h = 1e-6 * table.half_width
    dim = 2 * cfg.exo.N
    jac = np.zeros((3, dim))
    for j in range(dim):
        e = np.zeros((1, dim))
        e[0, j] = h
        vp, _ = table.evaluate(e)
        vm, _ = table.evaluate(-e)
        jac[:, j] = (vp - vm).ravel() / (2 * h)
    lin = np.vstack([Pi[1:, 1:], Gam[:, 1:]])
    rel = float(np.max(np.abs(jac - lin)) / np.max(np.abs(lin)))
    return {"collocation": coll, "all_nodes": all_nodes, "test": test, "n_test": n_test,
            "seed": seed, "jacobian_vs_linear": rel}


def _orbit_end_residual(cfg: Config, model: Model, table: RegulatorTable) -> float:
    """Max of (10a), (10c) at the element ends and of the continuity conditions."""
    d = table.data
    V = d["values"]
    W, T, A = V[0], V[1], V[2]
    pts = table.collocation_points().reshape(len(d["r_nodes"]), -1, 2)
    ends = np.concatenate([pts[:, 0], pts[:, -1]])
    vals, flow = table.evaluate(ends)
    pw, pt, al = vals.T
    V_d = cfg.mission.V_d
    fsx = ends @ model.S[1:, 1:].T @ model.F[1:]
    r_a = np.abs(fsx - (-V_d * np.tan(pt) + pw / np.cos(pt)))
    r_c = np.abs(flow[:, 1] - al)
    cont = np.abs(np.concatenate([T[:, -1] + T[:, 0], A[:, -1] + A[:, 0], W[:, 0]]))
    return float(max(np.max(r_a), np.max(r_c), np.max(cont)))


def regulator_hessian_q(design_table: RegulatorTable, model: Model, K: np.ndarray) -> np.ndarray:
    """Hessian of ``q_r`` w.r.t. ``eta2`` at 0 (central differences on the table).

    ``pi_z`` is linear, so only the table part contributes; the mappings are
    odd, so this is zero up to the differencing error.
    """
    dim = 2 * design_table.N
    n = dim + 1
    h = 1e-3 * design_table.half_width

    def qr(x: np.ndarray) -> float:
        vals, _ = design_table.evaluate(x.reshape(1, -1))
        return float(vals[0, 2] - K[1] * vals[0, 0] - K[2] * vals[0, 1])

    H = np.zeros((n, n))
    for i in range(dim):
        for j in range(dim):
            ei = np.zeros(dim)
            ej = np.zeros(dim)
            ei[i] = h
            ej[j] = h
            H[i + 1, j + 1] = (qr(ei + ej) - qr(ei - ej) - qr(ej - ei) + qr(-ei - ej)) / (4 * h * h)
    return H


def run_design(cfg: Config, progress: Progress | None = None) -> Design:
    """Run the whole off-line design, timing each stage.

    Raises
    ------
    designer.config.ConfigError
        Given gains that are not Hurwitz, or a ``[sensor]`` the controller cannot
        take (checked first: a latency longer than its history).
    designer.regulator.RegulatorError
        The regulator equations did not converge.
    """
    history_length(from_config(cfg), float(cfg.sampling.dt_control))  # consistency first
    say = progress or (lambda _msg: None)
    timing: dict[str, float] = {}
    t_all = time.perf_counter()

    def stage(name: str, fn: Callable[[], Any]) -> Any:
        say(f"[{name}] ...")
        t0 = time.perf_counter()
        out = fn()
        timing[name] = time.perf_counter() - t0
        say(f"[{name}] done in {timing[name]:.2f} s")
        return out

    # every matrix of the design is small (at most a few dozen rows): one BLAS thread.
    # A multi-threaded BLAS spends its time handing them between threads, and while
    # another process holds the other core the stability stage became 25-40 times
    # slower (issue 22, item 6; `python -m benchmarks.blas_threads` measures it)
    with threadpool_limits(limits=1, user_api="blas"):
        model = stage("model", lambda: build_model(cfg))
        gains = stage("gains", lambda: design_gains(cfg, model))
        table = stage("collocation", lambda: regulator.solve(cfg, model, say))
        residuals = stage("residuals", lambda: measure_residuals(cfg, model, table))
        hq = regulator_hessian_q(table, model, gains.K)
        stab = stage("stability", lambda: analyse(cfg, model, gains, hq))
        echo = stage("echo loop", lambda: echo_loop_margins(cfg, model, gains))
        clear = stage("clearance", lambda: clearance_params(cfg, cfg.sampling.dt_control))
    timing["total"] = time.perf_counter() - t_all
    return Design(cfg, model, gains, table, stab, residuals, timing, echo, clear)
