"""The two limits of ``bottomfollow bound``: full preview, and the sensor's preview.

Full preview (:func:`full_preview`): the best ``int e^2 dt`` over ``[t_ss, t_f]`` any
controller could reach knowing the whole seabed, the vehicle's state at ``t_ss`` free
(within the limits). A long window is split into overlapping windows solved in turn:
each plans ``window_s + overlap_s`` seconds from the state the previous one reached,
keeps its first ``window_s`` seconds, and the last plans up to ``t_f``; the overlap is
the preview each window has beyond what it keeps (``tests/test_bound.py`` checks the
split against one solve).

Sensor preview (:func:`sensor_preview`): a receding horizon that knows the seabed
exactly behind the vehicle and up to ``preview_m`` ahead of it (by default the
farthest point the echo sounder's beam reaches at ``h_d``, level:
``h_d tan(mount_deg + beam_deg / 2)``; the ideal altimeter sees straight down), and
beyond that the seabed extrapolated at its last slope. It re-plans every ping over a
horizon of ``horizon_s`` with q_ref held over each ping period (at most
:data:`MAX_INTERVAL_S`), flies the plan's first ping period on the plant (RK4 at
:data:`DENSE_DT_S`), and starts ``warmup_s`` before ``t_ss`` level at ``h_d`` above
the seabed. "Flying the mean" is the same receding horizon aiming at the mean depth of
the last ``mean_length_m`` of the seabed it has seen, re-planned every
``mean_replan_s``. The sensor-preview reference is the better of the
two (lower ``e_ss_rms``). It is a reference, not a bound: a controller with a model of
the seabed beyond the beam (the regulator's exo-system) may beat it.

Every figure is measured on the flown trajectory sampled every :data:`DENSE_DT_S`
(each interval re-integrated from its node) with the true seabed, on ``[t_ss, t_f]``
as ``simulate --json`` (``docs/interfaces.md``).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import Config, ConfigError
from ..instruments import from_config as sensors_from_config
from ..seabed import Seabed
from .ocp import BoundError, Vehicle, plan_solver, stepper

#: Control interval of the full-preview plan (s): q_ref is held this long.
FULL_INTERVAL_S = 0.1
#: Longest control interval of the receding horizon (s); shorter when the ping is faster.
MAX_INTERVAL_S = 0.2
#: Longest RK4 step inside a planning interval (s): at lambda_q = 5 1/s, lambda h = 0.5.
MAX_RK4_STEP_S = 0.1
#: Sampling of the flown trajectory for the figures (s): the control period's default.
DENSE_DT_S = 0.01


@dataclass(frozen=True)
class BoundOptions:
    """What ``bound`` computes, and how.

    Attributes
    ----------
    t_final : float
        Final time ``t_f`` (s), as ``simulate --t-final``.
    t_ss : float or None
        Start of the window (s; default ``0.6 t_f``), as ``simulate --t-ss``.
    full, sensor : bool
        Compute the full-preview limit, the sensor-preview reference.
    preview_m : float or None
        Known seabed ahead of the vehicle (m); ``None``: the beam's reach at ``h_d``.
    window_s, overlap_s : float
        Kept length and extra preview of each full-preview window (s).
    horizon_s : float
        Receding horizon (s).
    warmup_s : float
        The receding horizon starts this long before ``t_ss`` (s), or at 0.
    mean_length_m : float
        Seabed behind the known end that "flying the mean" averages (m).
    mean_replan_s : float
        Re-planning period of "flying the mean" (s).
    workers : int or None
        Processes (default: the machine's cores, at most the number of pieces).
    """

    t_final: float = 1000.0
    t_ss: float | None = None
    full: bool = True
    sensor: bool = True
    preview_m: float | None = None
    window_s: float = 80.0
    overlap_s: float = 20.0
    horizon_s: float = 6.0
    warmup_s: float = 20.0
    mean_length_m: float = 20.0
    mean_replan_s: float = 1.0
    workers: int | None = None

    @property
    def window_start(self) -> float:
        """``t_ss`` (s)."""
        return 0.6 * self.t_final if self.t_ss is None else float(self.t_ss)

    def validate(self, seabed: Seabed, V_d: float) -> None:
        """Raise :class:`ConfigError` naming the option (``--t-final``, ``--t-ss``,
        ``--preview``, ...) that is bad, or a window longer than the seabed."""
        tf = self.t_final
        if not (isinstance(tf, int | float) and math.isfinite(tf) and tf > 0):
            raise ConfigError("--t-final", f"must be a positive number of seconds, got {tf!r}")
        ts = self.window_start
        if not (math.isfinite(ts) and 0.0 <= ts < tf - FULL_INTERVAL_S):
            raise ConfigError("--t-ss", f"must be in [0, t_f) with t_f = {tf:g} s, got {ts:g}")
        if not (self.full or self.sensor):
            raise ConfigError("--preview", "nothing to compute")
        if self.preview_m is not None and not (math.isfinite(self.preview_m)
                                               and abs(self.preview_m) <= 100.0):
            raise ConfigError("--preview", f"a distance must be a finite number of metres "
                              f"within +/-100, got {self.preview_m!r}")
        for name, v in (("window_s", self.window_s), ("overlap_s", self.overlap_s),
                        ("horizon_s", self.horizon_s), ("mean_length_m", self.mean_length_m),
                        ("mean_replan_s", self.mean_replan_s)):
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"bound.{name}", f"must be > 0, got {v!r}")
        if not (math.isfinite(self.warmup_s) and self.warmup_s >= 0):
            raise ConfigError("bound.warmup_s", f"must be >= 0, got {self.warmup_s!r}")
        if self.workers is not None and self.workers < 1:
            raise ConfigError("--workers", f"must be an integer >= 1, got {self.workers!r}")
        reach = V_d * tf
        if seabed.analytic is None and reach > seabed.length + 1e-9:
            raise ConfigError("--t-final", f"the window reaches x = {reach:.0f} m at t_f = "
                              f"{tf:g} s, but seabed {seabed.name!r} is {seabed.length:.0f} m "
                              "long; shorten --t-final")


@dataclass
class Trajectory:
    """A flown trajectory sampled every :data:`DENSE_DT_S` and its figures."""

    t: np.ndarray
    z: np.ndarray
    theta: np.ndarray
    q_ref: np.ndarray
    e: np.ndarray
    altitude: np.ndarray
    metrics: dict[str, Any]


def beam_preview(cfg: Config) -> float:
    """Seabed known ahead of the vehicle (m): the farthest point of the configured echo
    sounder's beam on a level seabed ``h_d`` below a level vehicle,
    ``h_d tan(mount_deg + beam_deg / 2)`` (0 for the ideal, vertical altimeter)."""
    echo = sensors_from_config(cfg).echo
    if echo.vertical:
        return 0.0
    return cfg.mission.h_d * math.tan(math.radians(echo.mount_deg + 0.5 * echo.beam_deg))


def ping_period(cfg: Config) -> float:
    """Seconds between pings of the configured echo sounder (``sampling.dt_altimeter`` for
    one without a rate)."""
    rate = sensors_from_config(cfg).echo.rate_hz
    return cfg.sampling.dt_altimeter if rate is None else 1.0 / rate


def _figures(t: np.ndarray, S: np.ndarray, q_ref: np.ndarray, seabed: Seabed, v: Vehicle,
             t_ss: float, t_f: float) -> Trajectory:
    """The metrics of ``simulate --json`` on ``[t_ss, t_f]`` of samples ``t``, ``S``."""
    keep = t >= t_ss - 1e-9
    t, S, q_ref = t[keep], S[keep], q_ref[keep]
    zs = np.asarray(seabed.depth_at(v.V_d * t), dtype=float)
    e = zs - v.h_d - S[:, 0]
    alt = zs - S[:, 0]
    win = float(t[-1] - t[0])
    e2 = math.sqrt(float(np.trapezoid(e * e, t)))
    m = {"e_ss_2": e2, "e_ss_inf": float(np.max(np.abs(e))),
         "e_ss_rms": e2 / math.sqrt(win), "e_ss_mean": float(np.trapezoid(e, t)) / win,
         "t_ss": float(t_ss), "t_f": float(t_f), "window": [float(t_ss), float(t_f)],
         "altitude_min": float(np.min(alt)),
         "theta_max_deg": math.degrees(float(np.max(np.abs(S[:, 2])))),
         "q_ref_rms": math.sqrt(float(np.mean(q_ref[:-1] ** 2))) if q_ref.size > 1 else 0.0,
         "theta_rms_deg": math.degrees(math.sqrt(float(np.mean(S[:, 2] ** 2))))}
    return Trajectory(t, S[:, 0], S[:, 2], q_ref, e, alt, m)


def _dense(v: Vehicle, S: np.ndarray, Q: np.ndarray, h: float, t0: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each interval of a plan re-integrated from its node every :data:`DENSE_DT_S`.

    Returns the sample times, states (one row each) and the held q_ref; the last node
    closes the trajectory.
    """
    n_d = max(1, int(round(h / DENSE_DT_S)))
    n = Q.size
    step = stepper(v, h / n_d, 1).map(n)
    y = np.asarray(S[:n], dtype=float).T
    rows = [y.T]
    for _ in range(n_d - 1):
        y = np.asarray(step(y, Q[None, :]), dtype=float)
        rows.append(y.T)
    states = np.stack(rows, axis=1).reshape(n * n_d, 4)
    states = np.vstack([states, S[n:n + 1]])
    t = t0 + (h / n_d) * np.arange(n * n_d + 1)
    q = np.concatenate([np.repeat(Q, n_d), Q[-1:]])
    return t, states, q


# ----------------------------------------------------------------------- full preview


def _full_task(cfg: Config, seabed: Seabed, o: BoundOptions) -> dict[str, Any]:
    """The full-preview plan of ``[t_ss, t_f]`` in overlapping windows (module doc)."""
    v = Vehicle.from_config(cfg)
    h = FULL_INTERVAL_S
    t_ss, t_f = o.window_start, o.t_final
    n_total = int(round((t_f - t_ss) / h))
    n_keep = max(1, int(round(o.window_s / h)))
    n_win = min(n_total, n_keep + max(1, int(round(o.overlap_s / h))))
    n_sub = max(1, math.ceil(h / MAX_RK4_STEP_S - 1e-9))
    plan = plan_solver(v, n_win, h, n_sub)
    t_nodes = t_ss + h * np.arange(n_total + 1)
    zs_all = np.asarray(seabed.depth_at(v.V_d * t_nodes), dtype=float)
    S_all = np.zeros((n_total + 1, 4))
    Q_all = np.zeros(n_total)
    start, statuses, iters, solves = 0, [], 0, 0
    t0 = time.perf_counter()
    while True:
        last = start + n_win >= n_total
        a = n_total - n_win if last else start
        zs = zs_all[a:a + n_win + 1]
        guess = plan.guess(zs, v.h_d)
        if a > 0:  # the part already planned, then the guess
            known = min(start, a + n_win) - a
            g = guess.copy()
            Sg = g[:4 * (n_win + 1)].reshape(n_win + 1, 4)
            Sg[:known + 1] = S_all[a:a + known + 1]
            g[4 * (n_win + 1):4 * (n_win + 1) + known] = Q_all[a:a + known]
            guess = g
        s0 = None if a == 0 else S_all[a]
        where = f"on the full-preview window [{t_nodes[a]:g}, {t_nodes[a + n_win]:g}] s"
        S, Q, status, it, _ = plan.solve(zs, guess, s0, where)
        statuses.append(status)
        iters += it
        solves += 1
        if last:
            S_all[a:] = S
            Q_all[a:] = Q
            break
        S_all[a:a + n_keep + 1] = S[:n_keep + 1]
        Q_all[a:a + n_keep] = Q[:n_keep]
        start = a + n_keep
    t, states, q = _dense(v, S_all, Q_all, h, t_ss)
    tr = _figures(t, states, q, seabed, v, t_ss, t_f)
    worst = next((s for s in statuses if s != "Solve_Succeeded"), "Solve_Succeeded")
    tr.metrics.update({"solver_status": worst, "solves": solves, "iterations": iters,
                       "interval_s": h, "window_s": n_keep * h, "overlap_s": (n_win - n_keep) * h,
                       "solve_s": time.perf_counter() - t0})
    return {"trajectory": tr}


# ----------------------------------------------------------------------- receding horizon


@dataclass(frozen=True)
class _Seen:
    """The seabed a receding-horizon plan aims at, given what the vehicle has seen."""

    seabed: Seabed
    preview_m: float
    mean_length_m: float | None  # None: chase the seabed itself

    def slope_behind(self, x_e: float) -> float:
        """The seabed's slope just behind ``x_e`` (m/m): the last segment of a sampled
        seabed, the exact slope of the analytic one."""
        sb = self.seabed
        if sb.analytic is not None:
            return float(sb.slope_at(x_e))
        d = sb.spacing
        return (float(sb.depth_at(x_e)) - float(sb.depth_at(x_e - d))) / d

    def target(self, x: float, xs: np.ndarray) -> np.ndarray:
        """Depths (m) at the plan's nodes ``xs`` for a vehicle at ``x``."""
        sb = self.seabed
        x_e = x + self.preview_m
        if self.mean_length_m is None:
            z_e = float(sb.depth_at(x_e))
            known = np.asarray(sb.depth_at(np.minimum(xs, x_e)), dtype=float)
            return np.where(xs <= x_e, known, z_e + self.slope_behind(x_e) * (xs - x_e))
        n = int(min(401, max(2, round(self.mean_length_m / max(sb.spacing, 0.05)) + 1)))
        seen = np.asarray(sb.depth_at(np.linspace(x_e - self.mean_length_m, x_e, n)))
        return np.full(xs.shape, float(np.mean(seen)))


def _receding_task(cfg: Config, seabed: Seabed, o: BoundOptions, mean: bool, t_begin: float,
                   t_end: float) -> dict[str, Any]:
    """One piece ``[t_begin, t_end]`` of a receding-horizon run (module doc): the dense
    samples flown in it, started ``warmup_s`` earlier."""
    v = Vehicle.from_config(cfg)
    period = ping_period(cfg)
    k_int = max(1, math.ceil(period / MAX_INTERVAL_S - 1e-9))
    h = period / k_int
    n_sub = max(1, math.ceil(h / MAX_RK4_STEP_S - 1e-9))
    n = max(2, int(round(o.horizon_s / h)))
    plan = plan_solver(v, n, h, n_sub, warm=True)
    cold_plan = plan_solver(v, n, h, n_sub)
    replan = k_int * max(1, int(round(o.mean_replan_s / period))) if mean else k_int
    preview = beam_preview(cfg) if o.preview_m is None else float(o.preview_m)
    seen = _Seen(seabed, preview, o.mean_length_m if mean else None)
    plant = stepper(v, h, n_sub)  # the planner's own model: the plan is flown exactly
    t_start = max(0.0, t_begin - o.warmup_s)
    n_steps = int(round((t_end - t_start) / h))
    s = np.array([float(seabed.depth_at(v.V_d * t_start)) - v.h_d, 0.0, 0.0, 0.0])
    warm: tuple[np.ndarray, tuple[np.ndarray, np.ndarray]] | None = None
    nodes: list[np.ndarray] = [s]
    refs: list[float] = []
    solves = iters = 0
    while len(refs) < n_steps:
        t = t_start + h * len(refs)
        x = v.V_d * t
        zs = seen.target(x, x + v.V_d * h * np.arange(n + 1))
        where = f"in the receding horizon at t = {t:.2f} s"
        cold = plan.guess(zs, v.h_d)
        cold[:4] = s
        try:
            if warm is None:
                raise BoundError(where)
            S, Q, _, it, lam = plan.solve(zs, warm[0], s, where, warm[1])
        except BoundError:  # the first plan, or a warm start that failed: from a cold start
            S, Q, _, it, lam = cold_plan.solve(zs, cold, s, where)
        solves += 1
        iters += it
        m = min(replan, n_steps - len(refs))
        for j in range(m):
            s = np.asarray(plant(s, Q[j]), dtype=float).ravel()
            nodes.append(s)
            refs.append(float(Q[j]))
        warm = plan.shift(S, Q, lam, m, s)
    tt, states, qs = _dense(v, np.asarray(nodes), np.asarray(refs), h, t_start)
    keep = tt >= t_begin - 1e-9
    return {"t": tt[keep], "S": states[keep], "q": qs[keep], "solves": solves,
            "iterations": iters}


def _stitch(pieces: list[dict[str, Any]], cfg: Config, seabed: Seabed, o: BoundOptions,
            name: str) -> Trajectory:
    """The pieces of one receding-horizon run as one trajectory and its figures."""
    v = Vehicle.from_config(cfg)
    ts, Ss, qs = [], [], []
    for i, p in enumerate(pieces):
        last = i == len(pieces) - 1
        cut = slice(None) if last else slice(None, -1)
        ts.append(p["t"][cut])
        Ss.append(p["S"][cut])
        qs.append(p["q"][cut])
    tr = _figures(np.concatenate(ts), np.concatenate(Ss), np.concatenate(qs), seabed, v,
                  o.window_start, o.t_final)
    tr.metrics.update({"solver_status": "Solve_Succeeded",
                       "solves": sum(p["solves"] for p in pieces),
                       "iterations": sum(p["iterations"] for p in pieces),
                       "pieces": len(pieces), "strategy": name})
    return tr


# ----------------------------------------------------------------------- front door


@dataclass
class BoundResult:
    """What :func:`bound` computed.

    Attributes
    ----------
    full : Trajectory or None
        The full-preview limit.
    chase, mean : Trajectory or None
        The sensor-preview receding horizon chasing the seen seabed, and flying its mean.
    preview_m : float
        The known seabed ahead of the vehicle (m).
    wall_s : float
        Wall time (s).
    """

    full: Trajectory | None
    chase: Trajectory | None
    mean: Trajectory | None
    preview_m: float
    wall_s: float
    workers: int = 1
    warnings: list[str] = field(default_factory=list)

    @property
    def sensor(self) -> Trajectory | None:
        """The sensor-preview reference: the better of chasing and flying the mean."""
        if self.chase is None or self.mean is None:
            return None
        better = self.chase.metrics["e_ss_rms"] <= self.mean.metrics["e_ss_rms"]
        return self.chase if better else self.mean

    def sensor_json(self) -> dict[str, Any] | None:
        """The sensor-preview reference's figures, with both strategies'."""
        ref = self.sensor
        if ref is None or self.chase is None or self.mean is None:
            return None
        out = dict(ref.metrics)
        out.update({"preview_m": self.preview_m, "reference": ref.metrics["strategy"],
                    "chase": dict(self.chase.metrics), "mean": dict(self.mean.metrics)})
        return out


def _pieces(t0: float, t1: float, count: int) -> list[tuple[float, float]]:
    edges = np.linspace(t0, t1, count + 1)
    return [(float(a), float(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def _run(task: tuple[Any, ...]) -> dict[str, Any]:
    kind, args = task[0], task[1:]
    fn: Callable[..., dict[str, Any]] = _full_task if kind == "full" else _receding_task
    return fn(*args)


def bound(cfg: Config, seabed: Seabed, options: BoundOptions | None = None) -> BoundResult:
    """The physical limit and the sensor-preview reference on ``seabed`` (module doc).

    Parameters
    ----------
    cfg : Config
        The design's vehicle, autopilots, limits, mission and echo sounder.
    seabed : Seabed
        The seabed, flown from ``x = 0`` at ``V_d``.
    options : BoundOptions, optional
        Window, which limits, preview, windows and processes.

    Raises
    ------
    ConfigError
        Bad options, or a window longer than the seabed (exit 2).
    BoundError
        A solve did not converge (exit 1).
    """
    o = options or BoundOptions()
    o.validate(seabed, cfg.mission.V_d)
    t0 = time.perf_counter()
    t_ss, t_f = o.window_start, o.t_final
    workers = o.workers or os.cpu_count() or 1
    tasks: list[tuple[Any, ...]] = []
    if o.full:
        tasks.append(("full", cfg, seabed, o))
    n_chase = 0
    if o.sensor:
        # the receding horizon in pieces of at least 50 s, one per spare process
        n_chase = max(1, min(workers, int((t_f - t_ss) // 50.0) or 1))
        tasks += [("rh", cfg, seabed, o, False, a, b) for a, b in _pieces(t_ss, t_f, n_chase)]
        tasks.append(("rh", cfg, seabed, o, True, t_ss, t_f))
    workers = max(1, min(workers, len(tasks)))
    if workers == 1:
        results = [_run(task) for task in tasks]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(_run, tasks))
    full = results.pop(0)["trajectory"] if o.full else None
    chase = mean = None
    if o.sensor:
        chase = _stitch(results[:n_chase], cfg, seabed, o, "chase")
        mean = _stitch(results[n_chase:], cfg, seabed, o, "mean")
    preview = beam_preview(cfg) if o.preview_m is None else float(o.preview_m)
    return BoundResult(full, chase, mean, preview, time.perf_counter() - t0, workers)
