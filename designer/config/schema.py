"""Design configuration, the schema: the frozen dataclasses and their enums.

Each section of the TOML file is one frozen dataclass below, with the field's
unit, default and source (paper, Tables 1 and 2). The values are checked once,
by :mod:`.validate`, when :mod:`.load` builds a :class:`Config`; the rest of the
toolchain trusts them.

Every error is a :class:`ConfigError` whose message names the offending field
(``section.key``) and says why, on one line.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from enum import Enum, StrEnum
from typing import Any


class ConfigError(ValueError):
    """Invalid configuration; ``str(err)`` is a one-line message naming the field."""

    def __init__(self, field_name: str, why: str) -> None:
        super().__init__(f"{field_name}: {why}")
        self.field = field_name
        self.why = why


class CollocationMethod(StrEnum):
    """How the regulator equations (10) are discretised.

    ORBIT
        N = 1 only. The exo-system flow of eq. (6) is a rotation, so eq. (10)
        decouples into one periodic problem per circle ``|xi_osc| = r``. Each
        half-period is split at the zeros of ``pi_w`` (the kink of ``w|w|``,
        design notes, item 14) and collocated with Chebyshev-Lobatto points; the
        circles are Chebyshev points in ``r``. Spectrally accurate.
    CHEBYSHEV
        Tensor-product Chebyshev-Lobatto collocation over the oscillating
        coordinates ``(xi_1 .. xi_2N)`` (design notes, items 4-5). Any ``N``;
        algebraic convergence because of the kink.
    PAPER
        The paper's product Lagrange basis, eq. (15), on the same tensor grid,
        kept for comparison (badly conditioned, design notes, item 5).
    """

    ORBIT = "orbit"
    CHEBYSHEV = "chebyshev"
    PAPER = "paper"


class GainMode(StrEnum):
    """Where the gains ``K``, ``L1``, ``L2`` come from."""

    GIVEN = "given"
    LQR = "lqr"


# Paper, Table 2.
TABLE2_K = (22.4, 87.3, -55.2)
TABLE2_L1 = ((-4.0, 0.0), (-2.6, 0.0), (3.2, 0.0))
TABLE2_L2 = ((0.0, -0.4), (0.0, -1.4), (0.0, -1.0))


@dataclass(frozen=True)
class Vehicle:
    """Vertical-plane vehicle parameters (paper, Table 1).

    Attributes
    ----------
    mass : float
        Vehicle mass ``m`` (kg). Table 1: 30.
    X_udot, Z_wdot : float
        Added-mass derivatives (kg). Table 1: -2.2, -4.0.
    Z_w : float
        Linear heave damping (kg/s). Table 1: -3.
    Z_ww : float
        Quadratic heave damping ``Z_{w|w|}`` (kg/m). Table 1: -12.4.
    """

    mass: float = 30.0
    X_udot: float = -2.2
    Z_wdot: float = -4.0
    Z_w: float = -3.0
    Z_ww: float = -12.4

    @property
    def m_u(self) -> float:
        """Surge mass ``m_u = m - X_udot`` (kg)."""
        return self.mass - self.X_udot

    @property
    def m_w(self) -> float:
        """Heave mass ``m_w = m - Z_wdot`` (kg)."""
        return self.mass - self.Z_wdot


@dataclass(frozen=True)
class Mission:
    """Mission: horizontal speed ``V_d`` (m/s) and altitude ``h_d`` (m); Table 2."""

    V_d: float = 0.5
    h_d: float = 5.0


@dataclass(frozen=True)
class Limits:
    """Command saturations (Table 2) and the pitch envelope.

    Attributes
    ----------
    u_max : float
        ``|u_r| <= u_max`` (m/s). Table 2: 1.
    q_max : float
        ``|q_r| <= q_max`` (rad/s). Table 2: 0.5.
    theta_max_deg : float
        Pitch envelope (deg) the controller keeps the estimated pitch within.
    altitude_max : float
        Largest valid altimeter reading (m); larger samples are dropouts.
    """

    u_max: float = 1.0
    q_max: float = 0.5
    theta_max_deg: float = 45.0
    altitude_max: float = 100.0


@dataclass(frozen=True)
class Exo:
    """Fourier exo-system, eq. (6).

    Attributes
    ----------
    N : int
        Number of harmonics (Table 2: 1).
    T_x : float
        Fourier horizon (m) (Table 2: 100).
    amplitude : float
        Largest seabed harmonic amplitude the design must cover (m); the
        collocation box must contain it.
    """

    N: int = 1
    T_x: float = 100.0
    amplitude: float = 8.0


@dataclass(frozen=True)
class Collocation:
    """Discretisation of the regulator equations (10).

    Attributes
    ----------
    method : CollocationMethod or None
        ``None`` picks ORBIT for ``N = 1`` and CHEBYSHEV otherwise.
    half_width : float or None
        Half-width (m) of the box ``I = [-hw, hw]^(2N)`` over the oscillating
        exo-states. ``None``: ``box_margin * exo.amplitude``.
    box_margin : float
        Factor applied to ``exo.amplitude`` when ``half_width`` is not given.
    n_points : int or None
        Points per axis (tensor methods) or per half-period (ORBIT).
        ``None``: a default by method and ``N``.
    n_radial : int
        Circles (ORBIT only).
    n_test : int
        Seeded off-grid test points for ``residual_test`` (at least 1000).
    seed : int
        Seed of the test points.
    tol : float
        Newton tolerance on the max-norm of the collocation residual.
    """

    method: CollocationMethod | None = None
    half_width: float | None = 10.0
    box_margin: float = 1.25
    n_points: int | None = None
    n_radial: int = 8
    n_test: int = 1000
    seed: int = 1
    tol: float = 1e-12


@dataclass(frozen=True)
class Gains:
    """Controller and observer gains.

    ``mode = "given"`` uses ``K``, ``L1``, ``L2`` as written (Table 2 by
    default; the signs follow the paper: ``A_p + B_p K`` and ``A + L C``
    Hurwitz). ``mode = "lqr"`` computes them with python-control from the
    diagonal weights below (``L`` by duality).

    ``L2_poles`` (1/s, optional, either mode): place the seabed observer's
    poles, the eigenvalues of ``S + L2 F`` (the exo-system block of eq. 12),
    at these ``2N + 1`` distinct negative reals instead of using ``L2`` or
    ``Q_L2``/``R_L2``. The paper's Table 2 ``L2`` has time constants of 30 to
    110 s, too slow for seabeds that are not one harmonic of ``T_x``; about
    1 1/s suits the real transects (README, "Real seabeds").
    """

    mode: GainMode = GainMode.GIVEN
    K: tuple[float, ...] = TABLE2_K
    L1: tuple[tuple[float, ...], ...] = TABLE2_L1
    L2: tuple[tuple[float, ...], ...] = TABLE2_L2
    Q_K: tuple[float, ...] = (1.0, 1.0, 1.0)
    R_K: float = 1.0
    Q_L1: tuple[float, ...] = (1.0, 1.0, 1.0)
    R_L1: float = 1.0
    Q_L2: float = 0.01
    R_L2: float = 1.0
    L2_poles: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Sampling:
    """Sampling periods (s), Section 5: plant 1 ms, control 10 ms, altimeter 100 ms."""

    dt_control: float = 0.01
    dt_altimeter: float = 0.1
    dt_plant: float = 0.001
    newton_steps: int = 2


@dataclass(frozen=True)
class Autopilot:
    """First-order inner-loop bandwidths ``lambda_u``, ``lambda_q`` (1/s), eq. (18)."""

    lambda_u: float = 5.0
    lambda_q: float = 5.0


@dataclass(frozen=True)
class Disturbance:
    """Bounds used by the steady-state estimate of eq. (21).

    Attributes
    ----------
    noise_depth, noise_altitude : float
        Bounds of the measurement noise ``b_y`` (m).
    b_u : float
        Bound of the surge autopilot disturbance (m/s^2).
    b_q : float
        Bound of the pitch-rate autopilot disturbance (rad/s^2).
    """

    noise_depth: float = 0.05
    noise_altitude: float = 0.1
    b_u: float = 0.01
    b_q: float = 0.01


@dataclass(frozen=True)
class Safety:
    """Safety layer around the regulator (capture, envelope, altimeter faults).

    Attributes
    ----------
    depth_error_max : float or None
        Bound (m) of the depth error ``eta_z - pi_z`` fed to ``K`` in eq. (11c).
        Within it the regulator is untouched; beyond it the vehicle glides to
        the target at a bounded pitch. ``None``: ``0.8 theta_env |K_theta| / |K_z|``,
        so that the steady glide pitch is 80 % of the envelope.
    pitch_margin_deg : float
        The envelope acts on the pitch estimate at ``theta_max - margin`` (deg),
        so that the autopilot's lag keeps the true pitch within ``theta_max``.
    pitch_margin_ahrs_deg : float
        With an AHRS pitch (``bf_step_range`` with a valid pitch) a second envelope
        acts on the measured pitch at ``theta_max - pitch_margin_ahrs_deg`` (deg):
        ``q_r <= k_env (theta_max - margin - pitch)`` as well, which holds the true
        pitch within ``theta_max`` when the estimate lags it (only the autopilot's
        lag is left to cover).
    k_env : float
        Envelope gain (1/s): ``q_r <= k_env (theta_env - eta_theta)``.
    gate_m : float
        Altimeter innovation gate (m): a seabed depth ``depth + altitude`` more
        than ``gate_m`` from the last accepted one is an outlier ...
    gate_max_reject : int
        ... unless ``gate_max_reject`` samples in a row were rejected (a real
        step in the seabed is accepted after that many samples).
    outage_s : float
        Time (s) without a valid altitude after which the outage mode starts:
        climb ``outage_climb_m`` and hold that depth until the altimeter returns.
    outage_climb_m : float
        Climb (m) at the start of an outage.
    floor_m : float
        Altitude floor (m): when the measured altitude is more than
        ``floor_m`` below ``h_d`` while the regulator's depth error says less
        (the seabed observer lags on steep terrain), the measured deficit
        drives ``K`` instead.
    clearance_m : float or None
        Minimum altitude (m) the clearance layer enforces on both entry points, in
        ``(0, h_d)`` (docs/clearance.md). ``None``: ``0.4 h_d``, which leaves ``0.6 h_d``
        for a pull-up's loss from the worst pitch and for a step in the blind zone.
    slope_max : float or None
        Largest seabed slope ahead (rise over run, -) the clearance guarantee covers,
        in ``(0, tan theta_max)``. ``None``: ``tan(theta_max / 2)``: a vehicle climbing
        at the envelope outruns it with half the pitch range to spare.
    latency_margin_s : float
        How far (s, in ``[0, 5]``) the echo sounder's latency may be off the design's
        while the guarantee holds (docs/clearance.md).
    """

    depth_error_max: float | None = None
    pitch_margin_deg: float = 2.0
    pitch_margin_ahrs_deg: float = 0.5
    k_env: float = 2.0
    gate_m: float = 3.0
    gate_max_reject: int = 5
    outage_s: float = 5.0
    outage_climb_m: float = 5.0
    floor_m: float = 1.0
    clearance_m: float | None = None
    slope_max: float | None = None
    latency_margin_s: float = 1.0


#: Names of the sensor presets of :mod:`bottomfollow.designer.sim.sensors` (the
#: preset numbers and their sources live there; ``tests/test_sensors.py`` checks
#: that both lists agree).
SENSOR_PRESETS = ("ideal", "imagenex852", "ping2", "psa916")

#: Values ``no_return`` takes: what the echo sounder reports without an echo.
SENSOR_NO_RETURN = ("zero", "max_range", "nan")

#: The default ``[sensor]`` preset, of ``design``, ``simulate`` and ``montecarlo``
#: (README, Sensors): the Imagenex 852, the single-beam altimeter of the small AUVs
#: whose open-source autopilot supports one (LSTS DUNE's driver); 10 deg at 675 kHz.
DEFAULT_SENSOR = "imagenex852"


@dataclass(frozen=True)
class Sensor:
    """The sensors the design assumes (``[sensor]``): a preset plus overrides.

    The controller's echo-sounder path (``bf_step_range``) is designed for it (mount,
    beam, latency, noise; design notes, item 15), and ``simulate`` flies it
    (``--sensor`` replaces the preset). ``preset`` is one of
    :data:`SENSOR_PRESETS`; every other key, when given, replaces the preset's
    value (units and meaning: :class:`bottomfollow.designer.instruments.EchoSounder`,
    ``Ahrs`` and ``DepthSensor``; ``pitch_*`` are the AHRS's, ``depth_*`` the
    depth sensor's; ``ahrs = false``: the vehicle has no attitude sensor, the
    controller gets no pitch). ``None``: the preset's value. The default preset
    is :data:`DEFAULT_SENSOR` (a real instrument: the design is judged with the
    sensor it flies with); the paper's figures use ``ideal``.
    """

    preset: str = DEFAULT_SENSOR
    mount_deg: float | None = None
    beam_deg: float | None = None
    n_rays: int | None = None
    min_range_m: float | None = None
    max_range_m: float | None = None
    rate_hz: float | None = None
    sound_speed_mps: float | None = None
    processing_delay_s: float | None = None
    noise_m: float | None = None
    noise_rel: float | None = None
    dropout_prob: float | None = None
    no_return: str | None = None
    outlier_prob: float | None = None
    outlier_m: float | None = None
    sidelobe_deg: float | None = None
    sidelobe_incidence_deg: float | None = None
    pitch_noise_deg: float | None = None
    pitch_bias_deg: float | None = None
    depth_noise_m: float | None = None
    depth_rate_hz: float | None = None
    ahrs: bool | None = None

    def overrides(self) -> dict[str, Any]:
        """The keys given (not ``None``), without ``preset``."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.name != "preset" and getattr(self, f.name) is not None}


@dataclass(frozen=True)
class RangeObserver:
    """The seabed observer of the echo-sounder path (``bf_step_range``; design notes,
    item 15): a discrete Kalman filter of the exo-system (6) with the measurement
    model of the body-mounted beam. Units and ranges of every key:
    ``docs/parameters.md`` (:mod:`.parameters`).

    Attributes
    ----------
    floor_sigmas : float
        The altitude floor acts on the seabed below the vehicle this many standard
        deviations shallower than its estimate (safety while the filter converges).
    gate_sigmas : float
        A sample whose innovation exceeds ``max(safety.gate_m, gate_sigmas sqrt(S))``
        is an outlier (``S``: the innovation variance; on the echo-sounder path with the
        echo's dating error within ``safety.latency_margin_s`` added).
    pitch_sigma_deg : float
        Standard deviation (deg) of the direction the echo is placed with when the
        vehicle has no AHRS (the observer's own pitch estimate). The range noise the
        filter assumes grows by ``r (|sin phi| + |s| cos phi) sigma_theta``.
    direction_sigma_deg : float
        The same with an AHRS (at least the AHRS's noise and bias): the error of the
        answering-direction model itself.
    speed_sigma : float
        Initial standard deviation (-) of the speed-scale state ``delta``: the seabed
        passes below the vehicle at ``V_d (1 + delta)``, not at ``V_d`` (the vehicle's
        ground speed differs from ``V_d`` by the error of its heave estimate times
        ``sin theta``; no DVL measures it). ``delta`` is estimated with the exo-state
        (an extended Kalman filter), so a phase drift of the seabed model does not
        leave a lag. 0 with ``speed_process_gain = 0``: no such state.
    speed_process_gain : float
        Variance (-) by which ``delta`` may wander over one horizon ``T_x``.
    speed_max : float
        Bound of ``|delta|`` (-).
    tracker_slope_sigma : float or None
        Initial standard deviation of the plane's slope (-). ``None``: the
        guarantee's slope bound taken as uniform, ``safety.slope_max / sqrt 3`` (the
        slope is a random walk, with no stationary spread to start from).
    tracker_shrink : float
        The law takes the plane's slope ``s`` shrunk towards zero as
        ``s^3 / (s^2 + tracker_shrink^2 P_ss)`` (``P_ss`` its variance): a slope within
        about ``tracker_shrink`` standard deviations of zero is taken as none (the
        posterior of a seabed that is mostly level with sloped stretches), a larger one as
        it is. 0: as it is.
    """

    floor_sigmas: float = 3.0
    gate_sigmas: float = 5.0
    pitch_sigma_deg: float = 5.0
    direction_sigma_deg: float = 2.0
    speed_sigma: float = 0.01
    speed_process_gain: float = 1.0e-7
    speed_max: float = 0.1
    tracker_slope_sigma: float | None = None
    tracker_shrink: float = 1.0


@dataclass(frozen=True)
class Seabed:
    """The stated stochastic seabed model the echo-sounder estimator follows from
    (``bf_step_range``; ``docs/seabed-model.md`` gives the equations). Distances are
    the distance travelled ``x`` (m); a random walk of intensity ``w`` (per sqrt(m))
    grows in variance by ``w^2`` per metre. Units and ranges: ``docs/parameters.md``.

    The part the regulator follows: the mean depth, the exo-system's harmonics and
    the local slope; the part it rides over: the roughness, a power-law spectrum above
    the exo-system's band, which enters the measurement as correlated noise.

    Attributes
    ----------
    mean_walk : float
        The mean depth ``xi_0`` is a random walk in distance of this intensity
        (m/sqrt(m)).
    harmonic_walk : float
        Each coefficient of harmonic 1 is a random walk in distance of this intensity
        (m/sqrt(m)); harmonic ``i`` has ``harmonic_walk / i`` (amplitudes of a ``k^-2``
        spectrum). 0: the harmonics' amplitudes are known constants.
    harmonic_reversion : float
        The harmonics' coefficients revert to zero at this rate per metre (a first-order
        Gauss-Markov process in distance, correlation length ``1 / harmonic_reversion``),
        so that a trend is the mean's and not a harmonic's. 0: the exo-system's rotation,
        no reversion (the limit).
    slope_walk : float
        The local seabed slope is a random walk in distance of this intensity
        (1/sqrt(m)): planes meeting at breaks. The plane's slope is the exo-state's last
        element (``xi_0' = s``), and the law adds it to the first harmonic's slope. 0:
        the seabed has no slope beyond the harmonics' own, and no plane (compiled out,
        ``#if BF_TRACKER``).
    roughness_c : float
        The roughness, the relief the regulator rides over: a one-sided depth spectrum
        ``S(k) = roughness_c k^-roughness_beta`` (m^2 per rad/m, ``k`` in rad/m) on
        ``[k_lo, roughness_k_hi]``, ``k_lo`` the larger of the exo-system's band top
        ``(N + 1/2) 2 pi / T_x`` and the closed loop's bandwidth over ``V_d``. 0: no
        roughness. ``bottomfollow tune`` fills it from the survey's spectrum. The
        default is the roughness whose share of the measurement noise at the default
        design and echo sounder is 0.05 m, the hand-set floor it replaces (about what
        the shipped Bering transect's spectrum gives, 0.045 m).
    roughness_beta : float
        The spectrum's exponent (-).
    roughness_k_hi : float
        Top of the roughness band (rad/m): shorter relief is averaged over the beam's
        footprint.
    """

    mean_walk: float = 0.05
    harmonic_walk: float = 0.01
    harmonic_reversion: float = 0.04
    slope_walk: float = 0.02
    roughness_c: float = 4.0e-5
    roughness_beta: float = 2.0
    roughness_k_hi: float = 6.283185307179586


@dataclass(frozen=True)
class Config:
    """A complete design configuration."""

    name: str = "paper_real"
    vehicle: Vehicle = field(default_factory=Vehicle)
    mission: Mission = field(default_factory=Mission)
    limits: Limits = field(default_factory=Limits)
    exo: Exo = field(default_factory=Exo)
    collocation: Collocation = field(default_factory=Collocation)
    gains: Gains = field(default_factory=Gains)
    sampling: Sampling = field(default_factory=Sampling)
    autopilot: Autopilot = field(default_factory=Autopilot)
    disturbance: Disturbance = field(default_factory=Disturbance)
    safety: Safety = field(default_factory=Safety)
    sensor: Sensor = field(default_factory=Sensor)
    range_observer: RangeObserver = field(default_factory=RangeObserver)
    seabed: Seabed = field(default_factory=Seabed)

    @property
    def method(self) -> CollocationMethod:
        """The collocation method actually used."""
        if self.collocation.method is not None:
            return self.collocation.method
        return CollocationMethod.ORBIT if self.exo.N == 1 else CollocationMethod.CHEBYSHEV

    @property
    def half_width(self) -> float:
        """Half-width of the collocation box (m)."""
        if self.collocation.half_width is not None:
            return self.collocation.half_width
        return self.collocation.box_margin * self.exo.amplitude

    @property
    def n_points(self) -> int:
        """Points per axis (tensor) or per half-period (orbit)."""
        if self.collocation.n_points is not None:
            return self.collocation.n_points
        if self.method is CollocationMethod.ORBIT:
            return 22
        return {1: 17, 2: 7, 3: 4}.get(self.exo.N, 3)

    def to_dict(self) -> dict[str, Any]:
        """The configuration as plain data, defaults filled in (for ``design.json``)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if dataclasses.is_dataclass(value):
                out[f.name] = {k.name: _plain(getattr(value, k.name))
                           for k in dataclasses.fields(value)}
            else:
                out[f.name] = _plain(value)
        # defaults filled in: the resolved method, box and grid
        out["collocation"].update(method=self.method.value, half_width=self.half_width,
                                  n_points=self.n_points)
        return out


def _plain(value: Any) -> Any:
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value
