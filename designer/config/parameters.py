"""The table of parameters: every configuration key and every compiled-in constant, once.

Each :class:`Parameter` gives the name, the unit, the range, the meaning and the
test that covers it (issue 20, item 3). The defaults of the configuration keys are
the dataclasses' (:mod:`.schema`), read here and never restated; the values of the
compiled-in constants of the controller are stated here and only here (the
modules that use them import them: :data:`CONSTANTS`).

What is generated from the table:

* ``docs/parameters.md``, by ``python3 -m bottomfollow.designer.config.parameters >
  docs/parameters.md`` (``tests/test_parameters.py`` checks that the committed file
  is the command's output; ``BF_UPDATE_GOLDEN=1`` rewrites it);
* the one-line comments of the C constants (:func:`c_comment`; :func:`c_comments`
  gives them all, which the controller parameters pass to the templates as ``c_docs``).

``tests/test_parameters.py`` checks that every configuration key is listed once,
that every listed test exists, that every stated numeric range is the loader's,
and that the ``[sensor]`` keys marked :attr:`Kind.SCENARIO` are exactly those that
never reach the controller.

Ranges are written ``[lo, hi]``, ``(lo, hi]``, ``> 0``, ``>= 0``, ``< 0``, ``<= 0``
(machine-read by the test), or as words when a rule has no such form (a cross-field
rule, a choice); ``range_note`` adds the cross-field part.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from .schema import Config


class Kind(StrEnum):
    """What a parameter is."""

    #: A configuration key the design uses.
    CONFIG = "config"
    #: A ``[sensor]`` key the controller never sees: the simulator's instrument and
    #: fault injection (dropouts, outliers, what no echo reads as, the depth sensor's
    #: noise and rate, the blanking distance). It stays in ``[sensor]`` (user configs,
    #: the presets), marked here.
    SCENARIO = "scenario"
    #: Compiled into the controller and not configurable; the value is stated here.
    CONSTANT = "constant"


@dataclass(frozen=True)
class Parameter:
    """One row of the table.

    Attributes
    ----------
    name : str
        ``section.key`` for a configuration key, the Python name of a constant.
    unit : str
        SI unit (``-``: none).
    range : str
        Allowed values (see the module docstring for the form).
    meaning : str
        One sentence: what it is, and for a constant the model or safety rule it
        follows from.
    test : str
        ``tests/FILE.py::test_name``: the test that covers it.
    kind : Kind
        See :class:`Kind`.
    c_name : str
        The C macro it becomes (empty: none of its own; several: comma-separated).
    value : float or None
        The value, for a :attr:`Kind.CONSTANT` only.
    range_note : str
        The cross-field part of the range, if any.
    """

    name: str
    unit: str
    range: str
    meaning: str
    test: str
    kind: Kind = Kind.CONFIG
    c_name: str = ""
    value: float | None = None
    range_note: str = ""

    @property
    def c_names(self) -> tuple[str, ...]:
        """The C macros it becomes (:attr:`c_name` split at the commas)."""
        return tuple(n.strip() for n in self.c_name.split(",") if n.strip())

    @property
    def default(self) -> Any:
        """The default: the dataclass's for a key, the value for a constant."""
        if self.kind is Kind.CONSTANT:
            return self.value
        section, key = self.name.split(".")
        return getattr(getattr(Config(), section), key)


_T = "tests/test_parameters.py::"
RANGES = _T + "test_stated_ranges_are_enforced"
REACH = _T + "test_range_observer_keys_reach_the_controller"
SENSOR_REACH = _T + "test_sensor_keys_reach_the_controller_or_are_marked"
CONST = _T + "test_constants_are_the_controllers"
TRACKER = _T + "test_tracker_follows_from_the_slope_walk"
SEABED = "tests/test_seabed_model.py::test_q_and_r_follow_from_the_model"
LQR = "tests/test_design_core.py::test_lqr_gains_hurwitz_and_stability_positive"


def _c(name: str, unit: str, rng: str, meaning: str, test: str, c_name: str = "",
       note: str = "") -> Parameter:
    return Parameter(name, unit, rng, meaning, test, Kind.CONFIG, c_name, None, note)


def _s(name: str, unit: str, rng: str, meaning: str, test: str) -> Parameter:
    return Parameter(name, unit, rng, meaning, test, Kind.SCENARIO)


def _k(name: str, value: float, unit: str, rng: str, meaning: str, c_name: str) -> Parameter:
    return Parameter(name, unit, rng, meaning, CONST, Kind.CONSTANT, c_name, value)


#: Every configuration key and compiled-in constant, in the order of the TOML sections.
PARAMETERS: tuple[Parameter, ...] = (
    # [vehicle], paper Table 1
    _c("vehicle.mass", "kg", "> 0", "vehicle mass m (Table 1)",
       "tests/test_design_core.py::test_model_linearisation_closed_form"),
    _c("vehicle.X_udot", "kg", "", "surge added mass (Table 1); m_u = m - X_udot",
       "tests/test_design_core.py::test_model_linearisation_closed_form",
       note="m - X_udot > 0"),
    _c("vehicle.Z_wdot", "kg", "", "heave added mass (Table 1); m_w = m - Z_wdot",
       "tests/test_design_core.py::test_model_linearisation_closed_form",
       note="m - Z_wdot > 0 and m_w != m_u (the zero dynamics)"),
    _c("vehicle.Z_w", "kg/s", "< 0", "linear heave damping (Table 1), dissipative",
       "tests/test_design_core.py::test_model_linearisation_closed_form"),
    _c("vehicle.Z_ww", "kg/m", "<= 0", "quadratic heave damping Z_{w|w|} (Table 1)",
       "tests/test_design_core.py::test_linear_limit_matches_sylvester"),
    # [mission], Table 2
    _c("mission.V_d", "m/s", "> 0", "horizontal speed (Table 2)",
       "tests/test_design_core.py::test_model_linearisation_closed_form", "BF_V_D"),
    _c("mission.h_d", "m", "> 0", "desired altitude (Table 2)",
       "tests/test_codegen.py::test_closed_loop_sinusoid", "BF_H_D"),
    # [limits]
    _c("limits.u_max", "m/s", "> 0", "surge command saturation |u_r| (Table 2)",
       "tests/test_codegen.py::test_hostile_inputs_give_finite_limited_outputs", "BF_U_MAX",
       note=">= mission.V_d"),
    _c("limits.q_max", "rad/s", "> 0", "pitch-rate command saturation |q_r| (Table 2)",
       "tests/test_codegen.py::test_hostile_inputs_give_finite_limited_outputs", "BF_Q_MAX"),
    _c("limits.theta_max_deg", "deg", "(0, 85)", "pitch envelope the controller keeps the "
       "pitch within", "tests/test_safety.py::test_capture_generated_c"),
    _c("limits.altitude_max", "m", "", "largest valid altimeter reading; larger "
       "samples are dropouts", RANGES, "BF_ALTITUDE_MAX", note="> mission.h_d"),
    # [exo], eq. (6)
    _c("exo.N", "-", "[1, 3]", "number of harmonics of the exo-system (Table 2: 1)",
       "tests/test_design_core.py::test_harmonics_design", "BF_N_HARMONICS"),
    _c("exo.T_x", "m", "> 0", "Fourier horizon of the exo-system (Table 2: 100)",
       "tests/test_design_core.py::test_harmonics_design"),
    _c("exo.amplitude", "m", "> 0", "largest seabed harmonic amplitude the design covers",
       "tests/test_design_core.py::test_harmonics_design",
       note="<= the collocation box half-width"),
    # [collocation], eq. (10)
    _c("collocation.method", "-", "orbit, chebyshev, paper or none",
       "discretisation of the regulator equations (none: orbit for N = 1, else chebyshev)",
       "tests/test_design_core.py::test_residual_falls_with_grid", note="orbit needs N = 1"),
    _c("collocation.half_width", "m", "> 0", "half-width of the collocation box over the "
       "oscillating exo-states (none: box_margin x amplitude); a harmonic of at most this "
       "amplitude stays in the box at every phase, so bf_step_range projects a larger "
       "harmonic estimate onto it, the depth below kept (docs/seabed-model.md)",
       "tests/test_codegen.py::test_reference_table_equals_regulator_table",
       "BF_TAB_R, BF_AMP_MAX",
       note=">= exo.amplitude"),
    _c("collocation.box_margin", "-", "> 0", "box half-width over exo.amplitude when "
       "half_width is not given", "tests/test_seabed_analysis.py::test_sinusoid_candidates"),
    _c("collocation.n_points", "-", "[3, 64]", "points per axis (tensor) or per half-period "
       "(orbit); none: a default by method and N",
       "tests/test_design_core.py::test_residual_falls_with_grid", "BF_TAB_NS"),
    _c("collocation.n_radial", "-", "[3, 64]", "circles of the orbit table",
       "tests/test_codegen.py::test_table_interpolation_error", "BF_TAB_NR"),
    _c("collocation.n_test", "-", ">= 1000", "seeded off-grid points of residual_test",
       "tests/test_design_core.py::test_example_residuals"),
    _c("collocation.seed", "-", "any integer", "seed of the off-grid test points",
       "tests/test_design_core.py::test_example_residuals"),
    _c("collocation.tol", "-", "(0, 1e-06)", "Newton tolerance on the max-norm of the "
       "collocation residual", "tests/test_design_core.py::test_example_residuals"),
    # [gains]
    _c("gains.mode", "-", "given or lqr", "K, L1, L2 as written (Table 2) or by LQR from "
       "the weights below", LQR),
    _c("gains.K", "-", "3 numbers", "state-feedback gain of eq. (11c), A_p + B_p K Hurwitz",
       "tests/test_design_core.py::test_given_gain_not_hurwitz_is_config_error"),
    _c("gains.L1", "-", "3 x 2, second column 0", "vehicle-observer gain of eq. (11a)",
       "tests/test_codegen.py::test_params_are_plain_data_and_observer_matrices_are_backward_euler"),
    _c("gains.L2", "-", "(2N+1) x 2, first column 0", "seabed-observer gain of eq. (11b)",
       "tests/test_codegen.py::test_closed_loop_placed_seabed_observer"),
    _c("gains.Q_K", "-", "3 numbers >= 0", "LQR state weights of K (mode lqr)",
       LQR),
    _c("gains.R_K", "-", "> 0", "LQR input weight of K (mode lqr)",
       LQR),
    _c("gains.Q_L1", "-", "3 numbers >= 0", "LQR (dual) weights of L1 (mode lqr)",
       LQR),
    _c("gains.R_L1", "-", "> 0", "LQR (dual) measurement weight of L1 (mode lqr)",
       LQR),
    _c("gains.Q_L2", "-", "> 0", "LQR (dual) weight of L2 (mode lqr)",
       LQR),
    _c("gains.R_L2", "-", "> 0", "LQR (dual) measurement weight of L2 (mode lqr)",
       LQR),
    _c("gains.L2_poles", "1/s", "2N+1 distinct negative reals, or none",
       "poles of S + L2 F, placed instead of L2 (none: L2 or its LQR)",
       "tests/test_real_seabed.py::test_l2_poles_are_placed"),
    # [sampling], Section 5
    _c("sampling.dt_control", "s", "> 0", "control period", RANGES, "BF_DT",
       note=">= dt_plant"),
    _c("sampling.dt_altimeter", "s", "> 0", "altimeter period (a sensor without a rate of "
       "its own)", RANGES, note=">= dt_control"),
    _c("sampling.dt_plant", "s", "> 0", "simulator's plant step",
       "tests/test_simulate.py::test_bad_inputs", note="<= dt_control"),
    _c("sampling.newton_steps", "-", "[1, 10]", "Newton steps of the backward-Euler "
       "vehicle observer per period", RANGES, "BF_NEWTON_STEPS"),
    # [autopilot], eq. (18)
    _c("autopilot.lambda_u", "1/s", "> 0", "surge inner-loop bandwidth",
       "tests/test_design_core.py::test_regulator_blocks_structure"),
    _c("autopilot.lambda_q", "1/s", "> 0", "pitch-rate inner-loop bandwidth",
       "tests/test_simulate.py::test_multirate_loop_and_zoh"),
    # [disturbance], eq. (21)
    _c("disturbance.noise_depth", "m", ">= 0", "bound of the depth-sensor noise",
       "tests/test_simulate.py::test_measurement_faults_are_seeded_and_bounded"),
    _c("disturbance.noise_altitude", "m", ">= 0", "bound of the altimeter noise (the Kalman "
       "path takes std bound / sqrt 3)",
       "tests/test_simulate.py::test_measurement_faults_are_seeded_and_bounded", "BF_SIGMA0"),
    _c("disturbance.b_u", "m/s^2", ">= 0", "bound of the surge autopilot disturbance",
       "tests/test_simulate.py::test_measurement_faults_are_seeded_and_bounded"),
    _c("disturbance.b_q", "rad/s^2", ">= 0", "bound of the pitch-rate autopilot disturbance",
       "tests/test_simulate.py::test_measurement_faults_are_seeded_and_bounded"),
    # [safety]
    _c("safety.depth_error_max", "m", "> 0", "bound of the depth error fed to K (none: "
       "DEPTH_ERROR_GLIDE_FRACTION theta_env |K_theta| / |K_z|)",
       "tests/test_safety.py::test_capture_generated_c", "BF_E_MAX"),
    _c("safety.pitch_margin_deg", "deg", "", "the envelope acts on the pitch estimate "
       "at theta_max - margin", "tests/test_safety.py::test_capture_generated_c",
       "BF_THETA_ENV", note="in [0, limits.theta_max_deg)"),
    _c("safety.pitch_margin_ahrs_deg", "deg", "", "the second envelope acts on the "
       "AHRS pitch at theta_max - margin", "tests/test_range.py::test_envelope_on_the_ahrs_pitch",
       "BF_THETA_ENV_AHRS", note="in [0, limits.theta_max_deg)"),
    _c("safety.k_env", "1/s", "> 0", "envelope gain: q_r <= k_env (theta_env - pitch)",
       "tests/test_range.py::test_envelope_on_the_ahrs_pitch", "BF_K_ENV"),
    _c("safety.gate_m", "m", "> 0", "altimeter innovation gate", RANGES, "BF_GATE_M"),
    _c("safety.gate_max_reject", "-", "[0, 1000]", "outliers in a row after which a step "
       "of the seabed is accepted (0: the gate never rejects)",
       "tests/test_safety.py::test_capture_from_a_bad_observer_state", "BF_GATE_MAX_REJECT"),
    _c("safety.outage_s", "s", "> 0", "time without a valid altitude before the outage "
       "mode", "tests/test_safety.py::test_outage_climbs_then_holds_depth", "BF_ALT_OUTAGE_S",
       note=">= sampling.dt_altimeter"),
    _c("safety.outage_climb_m", "m", "> 0", "climb at the start of an outage",
       "tests/test_safety.py::test_outage_climbs_then_holds_depth", "BF_OUTAGE_CLIMB_M"),
    _c("safety.floor_m", "m", "> 0", "altitude deficit below h_d after which the measured "
       "deficit drives K", "tests/test_real_seabed.py::test_regulator_on_random_monterey_cuts",
       "BF_FLOOR_M"),
    _c("safety.clearance_m", "m", "", "minimum altitude the clearance layer enforces "
       "(none: 0.4 h_d; docs/clearance.md)",
       "tests/test_clearance.py::test_barrier_raises_q_ref_and_full_pull_up_at_the_clearance",
       note="in (0, mission.h_d)"),
    _c("safety.slope_max", "-", "", "largest seabed slope ahead the clearance guarantee "
       "covers (none: tan(theta_max / 2))",
       "tests/test_clearance.py::test_pull_up_over_a_ramp_at_the_slope_bound_keeps_clearance",
       note="in (0, tan limits.theta_max_deg)"),
    _c("safety.latency_margin_s", "s", "[0, 5]", "how far the echo sounder's latency may be "
       "off the design's while the clearance guarantee holds; the seabed model test takes "
       "an echo within the gate widened by the dating error this causes (uniform within "
       "it, std this / sqrt 3) for no evidence against the model",
       "tests/test_clearance.py::test_bad_clearance_config_is_exit_2", "BF_LAT_SIGMA"),
    # [sensor]: the instrument the design assumes; Kind.SCENARIO: the simulator's only
    _c("sensor.preset", "-", "ideal, imagenex852, ping2 or psa916", "the instrument; every "
       "other [sensor] key, when given, replaces the preset's value",
       "tests/test_sensors.py::test_presets_agree_with_the_config_and_validate"),
    _c("sensor.mount_deg", "deg", "[-45, 45]", "beam axis from the body's down axis, "
       "positive forward", SENSOR_REACH, "BF_MOUNT"),
    _c("sensor.beam_deg", "deg", "(0, 90)", "full beam width", SENSOR_REACH, "BF_HALF_BEAM"),
    _c("sensor.n_rays", "-", "[1, 101]", "rays across the cone (1: a pencil beam, "
       "BF_HALF_BEAM = 0)", SENSOR_REACH),
    _s("sensor.min_range_m", "m", ">= 0", "blanking distance: the simulator reports no echo "
       "nearer", "tests/test_sensors.py::test_unknown_preset_and_inconsistent_ranges"),
    _c("sensor.max_range_m", "m", "> 0", "maximum range; a reading at or beyond it is no "
       "return", SENSOR_REACH, "BF_RANGE_MAX"),
    _c("sensor.rate_hz", "Hz", "> 0", "ping rate (none: sampling.dt_altimeter); sets the "
       "periods a correction is spread over", SENSOR_REACH, "BF_SPREAD"),
    _c("sensor.sound_speed_mps", "m/s", "> 0", "sound speed of the two-way travel time "
       "(inf: none)", SENSOR_REACH, "BF_TWO_OVER_C"),
    _c("sensor.processing_delay_s", "s", ">= 0", "delay of the instrument's processing and "
       "link; dates each echo", SENSOR_REACH, "BF_DELAY"),
    _c("sensor.noise_m", "m", ">= 0", "range noise, constant part (std)", SENSOR_REACH,
       "BF_SIGMA0"),
    _c("sensor.noise_rel", "-", ">= 0", "range noise per metre of range (std)", SENSOR_REACH,
       "BF_SIGMA_REL"),
    _s("sensor.dropout_prob", "-", "[0, 1]", "fault injection: probability that a ping "
       "hears no echo", "tests/test_simulate.py::test_measurement_faults_are_seeded_and_bounded"),
    _s("sensor.no_return", "-", "zero, max_range or nan", "fault injection: what the "
       "simulated instrument reports without an echo",
       "tests/test_sensors.py::test_beyond_max_range_gives_the_no_return_value"),
    _s("sensor.outlier_prob", "-", "[0, 1]", "fault injection: probability of a spurious "
       "earlier echo", "tests/test_simulate.py::test_measurement_faults_are_seeded_and_bounded"),
    _s("sensor.outlier_m", "m", ">= 0", "fault injection: how much earlier a spurious echo "
       "comes at most",
       "tests/test_sensors.py::test_c_and_python_agree_with_ahrs_depth_sensor_and_faults"),
    _c("sensor.sidelobe_deg", "deg", "[0, 90)", "first side lobe from the axis (0: the "
       "instrument has none)", "tests/test_sensors.py::test_side_lobe_over_a_steep_slope",
       "BF_SIDELOBE"),
    _c("sensor.sidelobe_incidence_deg", "deg", "[0, 90]", "a lobe is heard within this of "
       "normal incidence", SENSOR_REACH, "BF_LOBE_REACH"),
    _c("sensor.pitch_noise_deg", "deg", ">= 0", "AHRS pitch noise (std); with the bias, a "
       "floor of the direction noise", SENSOR_REACH, "BF_SIGMA_PITCH"),
    _c("sensor.pitch_bias_deg", "deg", "any number", "AHRS pitch bias; with the noise, a "
       "floor of the direction noise", SENSOR_REACH, "BF_SIGMA_PITCH"),
    _s("sensor.depth_noise_m", "m", ">= 0", "the simulated depth sensor's noise (std); the "
       "design's depth noise is disturbance.noise_depth",
       "tests/test_sensors.py::test_c_and_python_agree_with_ahrs_depth_sensor_and_faults"),
    _s("sensor.depth_rate_hz", "Hz", "> 0", "the simulated depth sensor's rate (none: every "
       "control period)", "tests/test_sensors.py::test_unknown_preset_and_inconsistent_ranges"),
    _c("sensor.ahrs", "-", "true or false", "the vehicle has an attitude sensor: the "
       "controller gets a pitch", "tests/test_range.py::test_echo_loop_with_the_tracker_is_stable"),
    # [range_observer]: bf_step_range's Kalman seabed observer (design notes, item 15)
    _c("range_observer.floor_sigmas", "-", "> 0", "the altitude floor's seabed: the estimate "
       "this many std shallower", REACH, "BF_FLOOR_SIGMAS"),
    _c("range_observer.gate_sigmas", "-", "> 0", "innovation gate in innovation std (with "
       "safety.gate_m)", REACH, "BF_GATE_SIGMAS"),
    _c("range_observer.pitch_sigma_deg", "deg", "> 0", "std of the direction the echo is "
       "placed with, without an AHRS", REACH, "BF_SIGMA_PITCH"),
    _c("range_observer.direction_sigma_deg", "deg", "> 0", "the same with an AHRS (the "
       "answering-direction model's error)", REACH, "BF_SIGMA_PITCH"),
    _c("range_observer.speed_sigma", "-", "[0, 1]", "initial std of the speed-scale state "
       "delta (0 with speed_process_gain 0: delta stays 0)", REACH, "BF_SPEED_P0"),
    _c("range_observer.speed_process_gain", "-", "[0, 1]", "variance by which delta may "
       "wander over one horizon", REACH, "BF_SPEED_Q_DT"),
    _c("range_observer.speed_max", "-", "(0, 0.5]", "bound of |delta|", REACH, "BF_SPEED_MAX"),
    _c("range_observer.tracker_slope_sigma", "-", "(0, 10]", "initial std of the plane's "
       "slope (none: safety.slope_max / sqrt 3, the guarantee's slope bound as uniform)",
       REACH, "bf_p0"),
    _c("range_observer.tracker_shrink", "-", "[0, 100]", "the law's slope s^3 / (s^2 + "
       "shrink^2 P_ss): a slope within about this many std of zero is taken as none (0: s, "
       "the limit)", REACH, "BF_TRK_SHRINK2"),
    # [seabed]: the stated seabed model the estimator's Q and R follow from
    # (docs/seabed-model.md)
    _c("seabed.mean_walk", "m/sqrt(m)", "[0, 1]", "the mean depth xi_0: a random walk in "
       "distance of this intensity; its Q (0: a constant)", SEABED, "bf_q_dt"),
    _c("seabed.harmonic_walk", "m/sqrt(m)", "[0, 1]", "each coefficient of harmonic 1: a "
       "random walk in distance (harmonic i: / i); its Q (0: known amplitudes)", SEABED,
       "bf_q_dt"),
    _c("seabed.harmonic_reversion", "1/m", "[0, 1]", "the harmonics revert to zero at this "
       "rate per metre (Gauss-Markov in distance); Phi's damping (0: none)", SEABED, "bf_Phi"),
    _c("seabed.slope_walk", "1/sqrt(m)", "[0, 1]", "the local slope: a random walk in "
       "distance; Q of the plane's slope, the exo-state's last element (0: no slope "
       "process, no plane)", TRACKER, "BF_TRACKER"),
    _c("seabed.roughness_c", "m^2 (rad/m)^(beta-1)", "[0, 10]", "the relief ridden over: "
       "one-sided spectrum C k^-beta above the exo band; its long-run variance is R's "
       "share (0: none)", SEABED, "BF_SIGMA0"),
    _c("seabed.roughness_beta", "-", "[0, 6]", "the roughness spectrum's exponent", SEABED,
       "BF_SIGMA0"),
    _c("seabed.roughness_k_hi", "rad/m", "(0, 1000]", "top of the roughness band (shorter "
       "relief is averaged over the footprint)", SEABED, "BF_SIGMA0",
       note="> (N + 1/2) 2 pi / T_x, the exo band's top"),
    # compiled-in constants of the controller
    _k("THETA_EST_MAX_DEG", 80.0, "deg", ">= limits.theta_max_deg",
       "bound of the pitch estimate: beyond the envelope, below the 90-deg singularity of "
       "the vertical-plane model", "BF_THETA_EST_MAX"),
    _k("DEPTH_MAX", 1.0e4, "m", "> 0", "largest valid |depth|: deeper than any AUV rating, "
       "so a larger sample is a sensor fault", "BF_DEPTH_MAX"),
    _k("STATE_MAX", 1.0e6, "m, m/s, rad", "> 0", "largest |state| accepted before the "
       "observers re-initialise: far beyond any physical state, so only a numerical fault "
       "reaches it", "BF_STATE_MAX"),
    _k("RECENTER_M", 8.0, "m", "> 0", "distance the depth estimate may move from z_ref "
       "before z_ref follows it (keeps the observer's coordinates near the vehicle)",
       "BF_RECENTER_M"),
    _k("ALT_AGE_CAP", 2.0 ** 31 - 1, "control periods", "<= 2^31 - 1",
       "saturation of the altitude-age counter (an unsigned 32-bit count cannot wrap)",
       "BF_ALT_AGE_CAP"),
    _k("P_MIN", 1.0e-9, "m^2", "> 0", "floor of the Kalman covariance's diagonal: keeps it "
       "positive in single precision (float's epsilon on a 1-m^2 variance is 1e-7)",
       "BF_P_MIN"),
    _k("HIST_MAX", 256.0, "control periods", ">= 1", "longest depth/pitch history the "
       "latency may need (BF_HIST); a longer latency is a configuration error", "BF_HIST"),
    _k("DEPTH_ERROR_GLIDE_FRACTION", 0.8, "-", "(0, 1)", "default safety.depth_error_max: "
       "the steady capture glide pitches at this fraction of the envelope", "BF_E_MAX"),
    _k("SLOWEST_PING_HZ", 1.0, "Hz", "> 0", "slowest ping rate the estimator covers (issue 19: "
       "1 to 20 Hz): a correction is spread over at most 1 / (this dt) control periods",
       "BF_SPREAD_MAX"),
    _k("LOBE_REACH_SIGMAS", 3.0, "-", "> 0", "a side lobe may answer within "
       "sidelobe_incidence_deg plus this many std of the direction noise",
       "BF_LOBE_REACH"),
    _k("CLEARANCE_RISE_FRACTION", 0.8, "-", "(0, 1)", "the clearance layer covers rises up to "
       "tan(this x theta_env), theta_env = limits.theta_max_deg - safety.pitch_margin_deg: a "
       "pull-up at the envelope outruns them with a fifth of the pitch range to spare; "
       "safety.slope_max must lie below; before the capture, bf_step_range bounds the dive "
       "onto unseen ground by a rise of tan(this x theta_env) (docs/capture.md, item 5)",
       "BF_CLR_TOP"),
    _k("RANGE_KEEP_SIGMAS", 3.0, "-", "> 0", "bf_step_range's dive keeps the echo in range "
       "(docs/capture.md): the cone's nearest ray stays this many std of the direction "
       "noise (BF_SIGMA_PITCH) inside the angle at which the estimated seabed is at "
       "the instrument's maximum range", "BF_KEEP_M"),
    _k("CAPTURE_CONFIDENCE", 0.95, "-", "(0, 1)", "capture governor (docs/capture.md): a "
       "harmonic estimate that is noise alone passes at most half the table's feed-forward "
       "in this fraction of the periods (BF_CAPTURE_K2 = chi2 quantile(2N) / 2N)",
       "BF_CAPTURE_K2"),
    _k("PLANE_NODES", 17, "-", ">= 3", "Chebyshev points of the plane's table (the regulator "
       "table along the first harmonic's slope component, the capture governor's base): "
       "within 1.3e-6 of the table at 17 (tests/test_capture.py), 2,609 instructions fewer "
       "than a second table lookup", "BF_PLANE_N"),
    _k("MODEL_CONFIDENCE", 0.999, "-", "(0, 1)", "the seabed model's consistency test "
       "(docs/seabed-model.md, 'Model rejection'): the model is rejected, and the estimator "
       "re-seeded on the echoes, only where outliers would look as the echoes do with a "
       "probability below 1 - this", "BF_MODEL_RUN"),
    _k("OUTLIER_RATE_MAX", 0.1, "-", "(0, 1)", "largest fraction of echoes that are "
       "outliers the consistency test covers: gated echoes in a row that agree and carry "
       "BF_MODEL_RUN independent ones (the roughness's correlation counted, BF_ROUGH_L) "
       "are outliers with a probability below this^BF_MODEL_RUN <= 1 - MODEL_CONFIDENCE "
       "(the campaign flies 0.03)", "BF_MODEL_RUN"),
)


#: The constants by name (the modules that use them read the value here).
CONSTANTS: dict[str, Parameter] = {p.name: p for p in PARAMETERS if p.kind is Kind.CONSTANT}


def constant(name: str) -> float:
    """The value of the compiled-in constant ``name`` (:data:`CONSTANTS`)."""
    value = CONSTANTS[name].value
    if value is None:
        raise ValueError(f"constant {name} has no value in the parameter table")
    return value


def config_keys() -> list[str]:
    """Every ``section.key`` of :class:`~.schema.Config`, in the schema's order."""
    cfg = Config()
    out = []
    for f in dataclasses.fields(Config):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(value):
            out += [f"{f.name}.{k.name}" for k in dataclasses.fields(value)]
    return out


def c_comment(c_name: str) -> str:
    """The one-line comment of the C macro or array ``c_name``: the rows that become it,
    each as ``from NAME (UNIT): MEANING`` (the unit is the row's, which the C may convert
    to SI: degrees to radians).

    Raises
    ------
    KeyError
        If no row becomes ``c_name``.
    ValueError
        If the text would end a C comment.
    """
    rows = [p for p in PARAMETERS if c_name in p.c_names]
    if not rows:
        raise KeyError(f"{c_name} is in no row of the parameter table")
    text = "; ".join(f"from {p.name} ({p.unit}): {p.meaning}" for p in rows)
    if "*/" in text or "\n" in text:
        raise ValueError(f"the comment of {c_name} would end a C comment or a line")
    return text


def c_comments() -> dict[str, str]:
    """:func:`c_comment` of every C name of the table, for the templates (plain data)."""
    return {name: c_comment(name) for name in sorted({n for p in PARAMETERS for n in p.c_names})}


def _fmt(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, StrEnum):
        return str(value.value)
    if isinstance(value, float):
        if math.isfinite(value) and value == int(value) and abs(value) < 2.0 ** 53:
            return str(int(value))
        return f"{value:g}"
    if isinstance(value, tuple):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def markdown() -> str:
    """``docs/parameters.md``: the table, a section per kind."""
    out = ["# Parameters", "",
           "Generated from `designer/config/parameters.py` by `python3 -m "
           "bottomfollow.designer.config.parameters > docs/parameters.md`; do not edit "
           "(`tests/test_parameters.py` checks it is up to date). Defaults are "
           "`default_config()`'s (the dataclasses of `designer/config/schema.py`).", ""]
    titles = {
        Kind.CONFIG: ("Configuration keys", "The keys of the TOML file that the design uses."),
        Kind.SCENARIO: ("Simulator-only `[sensor]` keys",
                        "These `[sensor]` keys never reach the controller: they are the "
                        "simulator's instrument and fault injection (scenario keys). They "
                        "stay in `[sensor]`, where the presets and user configurations "
                        "have them; `tests/test_parameters.py` checks that changing one "
                        "leaves the controller's constants unchanged."),
        Kind.CONSTANT: ("Compiled-in constants of the controller",
                        "Not configurable; each follows from the rule stated."),
    }
    for kind in Kind:
        title, intro = titles[kind]
        out += [f"## {title}", "", intro, "",
                "| name | unit | range | default | meaning | C | test |",
                "|---|---|---|---|---|---|---|"]
        for p in PARAMETERS:
            if p.kind is not kind:
                continue
            rng = p.range
            if p.range_note:
                rng = f"{rng}; {p.range_note}" if rng else p.range_note
            c = ", ".join(f"`{n}`" for n in p.c_names)
            default = ("the preset's" if p.name.startswith("sensor.") and p.default is None
                       else _fmt(p.default))
            cells = [f"`{p.name}`", p.unit, rng, default, p.meaning, c, f"`{p.test}`"]
            out.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":  # pragma: no cover - the docs command
    sys.stdout.write(markdown())
