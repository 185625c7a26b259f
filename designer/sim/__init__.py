"""Closed-loop simulation of the bottom-following loop, baselines, Monte Carlo.

Plant (vertical plane, paper eqs. 1a-c, 2b, and the first-order autopilots of
eq. 18), state ``s = [x, z, w, theta, u, q]``::

    x'     = u cos th + w sin th                                  (1a)
    z'     = -u sin th + w cos th + w_c(t)                        (1b) + current
    w'     = (m_u u q + Z_w w + Z_ww w |w|) / m_w                 (2b), tau_e = 0
    th'    = q                                                    (1c)
    u'     = lambda_u (u_ref - u) + b_u(t)                        (18a)
    q'     = lambda_q (q_ref - q) + b_q(t)                        (18b)

Parameters: ``m_u = m - X_udot``, ``m_w = m - Z_wdot``, ``Z_w``, ``Z_ww`` from
Table 1 of the paper (``cfg.vehicle``: m = 30 kg, X_udot = -2.2 kg,
Z_wdot = -4.0 kg, Z_w = -3 kg/s, Z_ww = -12.4 kg/m); autopilot bandwidths
``lambda_u``, ``lambda_q`` from ``cfg.autopilot`` (default 5 1/s; the
linearised loop needs more than ``lambda_critical`` ~ 0.15 1/s).

Vertical current: ``w_c`` (m/s, positive down, NED) is an irrotational
current, so ``u``, ``w`` are velocities *relative to the water* (the
hydrodynamics of eq. 2b act on them; Fossen 2021, Sec. 10.3: for a constant
irrotational current the rigid-body terms can be written in relative
velocities). The body-frame current is ``(-sin th, cos th) w_c``; adding it to
``(u, w)`` in eqs. (1a, 1b) gives the equations above: the current simply adds
to the NED depth rate. The surge autopilot holds the speed through water.

6-DOF plant (``SimOptions.plant = "sixdof"``, C back end only): the vehicle of
:mod:`designer.sixdof` (Table 1 plus Fossen's REMUS 100) with its surge,
pitch-rate and heading inner loops, state ``[x, y, z, phi, theta, psi, u, v,
w, p, q, r, delta_s, delta_r, T]``. The loop, the measurements, the metrics
and the log see its vertical-plane view ``[x, z, w, theta, u, q]`` (north
position, depth, body heave, pitch, surge, pitch rate); the altimeter stays
vertical in NED. ``b_u``, ``b_q`` add to ``u'``, ``q'`` and ``w_c`` to the
depth rate, as here.

Altitude: with the default sensor ``ideal``, ``h = z_s(x) - z``, the *vertical*
distance from the vehicle to the seabed below it (the echo sounder is taken as
pointing straight down in NED). ``SimOptions.sensor`` (``--sensor``) picks a
real instrument instead (:mod:`.sensors`: a beam fixed to the hull, ray-cast
against the seabed, with its rate, latency, noise, blanking and maximum range,
no-return value and side lobes; an AHRS and a depth sensor); the controller
then receives the raw range along the beam through the same altitude input.

Multi-rate loop (design notes, item 10): the plant is integrated by RK4 at
``dt_plant`` (1 ms); the controller runs every ``dt_control`` (10 ms) with a
zero-order hold on ``(u_ref, q_ref)``; depth is measured at every control
step; the altimeter gives a sample every ``dt_altimeter`` (100 ms), passed
with ``altitude_fresh = 1`` (between samples the last sample is passed with
``altitude_fresh = 0``); with a real sensor, one ping every ``1 / rate_hz``,
delivered after its latency (:mod:`.sensors`). The controller is initialised (``init``) from the
first measurements at ``t = 0`` and stepped at ``t = 0, dt, 2 dt, ...``.

Two back ends compute the same thing:

* ``c`` -- a small C core (the plant, the loop, the seabed as a sampled array
  with linear interpolation or the analytic sinusoid, the ``simple`` and
  ``pid`` controllers, and the generated ``bf_controller.c`` for
  ``regulator``), compiled at run time with ``cc -O2 -std=c99 -shared -fPIC``
  and cached per source hash (:func:`cache_dir`), loaded with ctypes.
* ``python`` -- the same loop in Python, one plant step at a time (slow: for
  short runs and for checking), driving any Python controller object.

All random inputs (noise, dropouts, outliers, disturbance signals) are drawn
up front with ``numpy.random.default_rng(seed)``, so both back ends see the
same ones.

Metrics (``docs/interfaces.md``): ``e_ss(t) = z_s(x(t)) - h_d - z(t)`` sampled at
every plant step; the steady-state window is ``[t_ss, t_f]`` (default
``t_ss = 0.6 t_f``: the paper's Fig. 5 shows ``[600, 1000]`` s);
``e_ss_2 = sqrt(int e^2 dt)`` (trapezoidal rule), ``e_ss_inf = max |e|``,
``e_ss_rms = e_ss_2 / sqrt(t_f - t_ss)``. ``altitude_min`` and
``theta_max_deg`` are over the whole run (safety figures); the ``*_ss``
variants over the window. Pitch activity on the window: ``q_ref_rms`` (rad/s,
over the control steps) and ``theta_rms_deg`` (over the plant samples).
``converged`` = every state stayed finite, the vehicle never touched the
seabed (true altitude > 0 at every plant step), and ``max |e|`` over the last
quarter of the window is at most ``converge_tol`` (default ``0.5 h_d``).

Modules, from the bottom up: :mod:`.sixdof` (the 6-DOF parameters),
:mod:`.layout` (the layouts shared with C), :mod:`.sensors` (the sensor
models), :mod:`.scenario` (options), :mod:`.runspec`, :mod:`.metrics`,
:mod:`.plants` and :mod:`.loop` (the Python back end), :mod:`.core` (the C back
end, sources in ``csrc/``), :mod:`.controllers`, :mod:`.run` (:func:`simulate`),
:mod:`.dask`, :mod:`.montecarlo` and :mod:`.campaign` (the safety campaign's runs).
"""

from .campaign import campaign_worker, clearance_figures, run_figures
from .controllers import ControllerSetup, make_controller
from .core import (
    build_core,
    cache_dir,
    core_source,
    run_c,
    sixdof_rhs_c,
    sounder_cast_c,
)
from .dask import DASK_TIMEOUT_S, check_dask_address
from .layout import CTRL_KIND, LOG_COLUMNS, M_FIELDS, P_FIELDS, M, P
from .loop import run_python
from .metrics import SimResult, finish_metrics
from .montecarlo import (
    MC_PARAMETERS,
    MonteCarloResult,
    monte_carlo,
    perturbed_vehicles,
)
from .run import simulate
from .runspec import RunSpec, build_spec, timed_sensors
from .scenario import (
    BACKENDS,
    CONTROLLERS,
    PAPER_Z0,
    PLANTS,
    Plant,
    Scenario,
    SimOptions,
    SimulationError,
    default_initial_depth,
)
from .sensors import PRESETS as SENSOR_PRESETS
from .sensors import Ahrs, DepthSensor, EchoSounder, NoReturn, Sensors

__all__ = [
    "BACKENDS", "CONTROLLERS", "CTRL_KIND", "DASK_TIMEOUT_S", "LOG_COLUMNS",
    "MC_PARAMETERS", "M", "M_FIELDS", "P", "PAPER_Z0", "PLANTS", "P_FIELDS", "ControllerSetup",
    "MonteCarloResult", "Plant", "RunSpec", "Scenario", "SimOptions", "SimResult",
    "SimulationError", "build_core", "build_spec", "cache_dir", "check_dask_address",
    "core_source", "default_initial_depth", "finish_metrics", "make_controller", "monte_carlo",
    "perturbed_vehicles", "run_c", "run_python", "simulate", "sixdof_rhs_c",
    "SENSOR_PRESETS", "Ahrs", "DepthSensor", "EchoSounder", "NoReturn", "Sensors",
    "sounder_cast_c", "timed_sensors", "campaign_worker", "clearance_figures", "run_figures",
]
