"""Run options of the simulator: the plant, the scenario (disturbances, sensor faults), the
run options and the default initial depth."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from ..config import Config, ConfigError, Vehicle
from ..seabed import Seabed
from .sensors import Sensors
from .sixdof import SixDofParams

CONTROLLERS = ("regulator", "simple", "pid")
BACKENDS = ("auto", "c", "python")

#: Paper's initial depth for the real seabed (design notes, item 11).
PAPER_Z0 = 30.0

#: Largest latency error a scenario may give (s): beyond the 1 s the safety campaign
#: covers (issue 19), with room; the echo sounder's ring buffer bounds it anyway.
MAX_LATENCY_ERROR_S = 5.0


class SimulationError(RuntimeError):
    """The simulation could not be run (no C compiler, missing controller, ...): exit 1."""


class Plant(StrEnum):
    """The simulated vehicle: the vertical-plane model (module docstring) or the
    6-DOF vehicle with its inner loops (:mod:`designer.sixdof`, C back end only)."""

    VERTICAL = "vertical"
    SIXDOF = "sixdof"

    @classmethod
    def parse(cls, value: Any) -> Plant:
        """``vertical``, ``sixdof`` or the CLI spelling ``6dof``; else :class:`ConfigError`."""
        v = str(value).strip().lower()
        if v == "6dof":
            return cls.SIXDOF
        try:
            return cls(v)
        except ValueError:
            raise ConfigError("plant", f"unknown plant {value!r}; choose vertical or 6dof"
                              ) from None


#: CLI spellings: ``6dof`` is the REMUS 100 set (``SixDofParams()``), ``6dof-paper``
#: the same vehicle with the paper's inner-loop assumptions
#: (``SixDofParams.paper_assumptions()``).
PLANTS = ("vertical", "6dof", "6dof-paper")


# ------------------------------------------------------------------ options


@dataclass(frozen=True)
class Scenario:
    """Disturbances and sensor faults of a run (all zero: the nominal run).

    Attributes
    ----------
    noise_depth, noise_altitude : float
        Bounds (m) of uniform additive noise on the depth (every control step)
        and altitude (every altimeter sample).
    b_u, b_q : float
        Bounds of the autopilot disturbances of eq. (18) (m/s^2, rad/s^2):
        each is a sum of three sinusoids with seeded frequencies in
        [0.05, 1] rad/s and phases, scaled so that ``|b| <= bound``.
    current_mean, current_amp : float
        Vertical current ``w_c(t)`` (m/s, positive down): mean plus a bounded
        sum of three slow sinusoids (0.01 to 0.1 rad/s) of total amplitude
        ``current_amp``.
    dropout_prob : float
        Probability that an altimeter sample is a dropout (NaN is passed).
    outlier_prob, outlier_size : float
        Probability that an altimeter sample is an outlier, and its size: the
        sample is off by ``U(-outlier_size, outlier_size)`` m.
    ping_rate_hz : float
        The echo sounder pings at this rate (Hz) instead of its own; ``1 /
        ping_rate_hz`` must be a multiple of the control period. 0: the
        instrument's rate. The design keeps the rate it assumes.
    latency_error_s : float
        The instrument delivers its samples this much later (s; negative:
        earlier) than the design assumes: the plant's processing delay is the
        configured one plus this, and must stay >= 0.
    echo_loss_prob : float
        Probability that a ping hears no echo, on top of the instrument's own
        dropouts: the instrument reports its no-return value (0, its maximum
        range or NaN, :class:`~.sensors.NoReturn`), not NaN as ``dropout_prob``.
    burst_s, burst_every_s : float
        Bursts of lost echoes (no-return value, as ``echo_loss_prob``): each
        lasts ``burst_s`` seconds; they start at the events of a Poisson
        process of mean interval ``burst_every_s`` seconds (> 0). ``burst_s =
        0``: none.

    The lost echoes and the bursts are drawn after every other random input of
    the run, so a run without them is the same, bit for bit, as before they
    existed.
    """

    noise_depth: float = 0.0
    noise_altitude: float = 0.0
    b_u: float = 0.0
    b_q: float = 0.0
    current_mean: float = 0.0
    current_amp: float = 0.0
    dropout_prob: float = 0.0
    outlier_prob: float = 0.0
    outlier_size: float = 3.0
    ping_rate_hz: float = 0.0
    latency_error_s: float = 0.0
    echo_loss_prob: float = 0.0
    burst_s: float = 0.0
    burst_every_s: float = 60.0

    @classmethod
    def from_config(cls, cfg: Config) -> Scenario:
        """The disturbed scenario: the bounds of ``cfg.disturbance`` plus a slow
        2 cm/s vertical current, 5 % altimeter dropouts and 1 % outliers of up to 3 m."""
        d = cfg.disturbance
        return cls(noise_depth=d.noise_depth, noise_altitude=d.noise_altitude, b_u=d.b_u,
                   b_q=d.b_q, current_mean=0.0, current_amp=0.02, dropout_prob=0.05,
                   outlier_prob=0.01, outlier_size=3.0)

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the first bad field."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise ConfigError(f"scenario.{f.name}", f"must be a finite number, got {v!r}")
            if f.name not in ("current_mean", "latency_error_s") and v < 0:
                raise ConfigError(f"scenario.{f.name}", f"must be >= 0, got {v:g}")
        for name in ("dropout_prob", "outlier_prob", "echo_loss_prob"):
            if getattr(self, name) > 1.0:
                raise ConfigError(f"scenario.{name}", "is a probability, must be <= 1")
        if not self.burst_every_s > 0.0:
            raise ConfigError("scenario.burst_every_s", f"must be > 0, got {self.burst_every_s:g}")
        if abs(self.latency_error_s) > MAX_LATENCY_ERROR_S:
            raise ConfigError("scenario.latency_error_s", f"must be within +/-"
                              f"{MAX_LATENCY_ERROR_S:g} s, got {self.latency_error_s:g}")


@dataclass(frozen=True)
class SimOptions:
    """One run: duration, window, initial state, disturbances, seed, logging.

    Attributes
    ----------
    t_final : float
        Final time ``t_f`` (s).
    t_ss : float or None
        Start of the steady-state window (s); ``None``: ``0.6 t_final``.
    z0 : float or None
        Initial depth (m). ``None``: :func:`default_initial_depth`.
    x0, w0, theta0, q0 : float
        Initial along-track position (m), heave (m/s), pitch (rad), pitch rate.
    u0 : float or None
        Initial surge speed (m/s); ``None``: ``V_d`` (cruising at the start).
    scenario : Scenario
        Disturbances and sensor faults (default: none).
    seed : int
        Seed of every random input of the run.
    vehicle : Vehicle or None
        Plant parameters if they differ from the design's (Monte Carlo).
    log_dt : float or None
        Logging period (s, rounded to control steps); ``None``: no log.
    converge_tol : float or None
        ``converged`` needs ``max |e|`` over the last quarter of the window
        at most this (m); ``None``: ``0.5 h_d``.
    plant : Plant or str
        ``vertical`` (default) or ``sixdof`` (also ``6dof``): the 6-DOF vehicle
        of :mod:`designer.sixdof`; its Table 1 terms come from ``vehicle``
        (or ``cfg.vehicle``), so the Monte Carlo perturbs them too.
    sixdof : SixDofParams or None
        The 6-DOF parameters beyond Table 1; ``None``: ``SixDofParams()``.
    sensor : Sensors or str or None
        The sensors the plant measures with (:mod:`.sensors`): a preset name
        (``ideal``: the vertical altitude below the vehicle, the paper's; or a
        real instrument) or a :class:`~.sensors.Sensors`; ``None``: the
        configuration's ``[sensor]``, the instrument the design assumes. The API's
        default is ``ideal`` (the paper's figures); the command line's is ``None``.
    """

    t_final: float = 1000.0
    t_ss: float | None = None
    z0: float | None = None
    x0: float = 0.0
    w0: float = 0.0
    theta0: float = 0.0
    u0: float | None = None
    q0: float = 0.0
    scenario: Scenario = field(default_factory=Scenario)
    seed: int = 0
    vehicle: Vehicle | None = None
    log_dt: float | None = 0.1
    converge_tol: float | None = None
    plant: Plant | str = Plant.VERTICAL
    sixdof: SixDofParams | None = None
    sensor: Sensors | str | None = "ideal"


def default_initial_depth(seabed: Seabed, cfg: Config) -> float:
    """Initial depth when the run does not give one.

    The paper starts the real-seabed runs at ``z(0) = 30`` m (design notes, item 11).
    That is kept wherever the seabed at the start is at least ``h_d`` below
    30 m; otherwise (the Portsmouth transect is 12-16 m deep, the Monterey
    rims about 30 m) and for the sinusoid (the brief: start near the seabed;
    the design is local) the run starts at the target depth
    ``z_s(x0) - h_d``, with the observers started from the measurements.
    """
    target = float(seabed.depth_at(0.0)) - cfg.mission.h_d
    if seabed.analytic is not None:
        return target
    return PAPER_Z0 if PAPER_Z0 <= target else target
