"""A 6-DOF vehicle plant for the closed-loop simulator (the paper's Section 5 check).

The paper designs in the vertical plane and says its 6-DOF simulation differs
"almost negligibly"; its 6-DOF model is not given (design notes, item 13). This module
is that model: Table 1 of the paper for the vertical-plane terms it gives
(``cfg.vehicle``: m, X_udot, Z_wdot, Z_w, Z_ww) and, for everything else, ONE
published set: Fossen's REMUS 100 model in the Python Vehicle Simulator,

    ``cybergalactic/PythonVehicleSimulator``,
    ``src/python_vehicle_simulator/vehicles/remus100.py`` at commit
    ``7e1db8edeafed3bdb24874013dd9259a10fb19ff`` (with ``lib/gnc.py``:
    ``Hmtrx``, ``m2c``, ``gvect``, ``crossFlowDrag``, ``forceLiftDrag``).

Every number of :class:`SixDofParams` names its source. The formulas that
Fossen evaluates (spheroid inertias, Lamb's k-factors, damping from time
constants and damping ratios) are evaluated once here and written down as
numbers; :func:`fossen_remus100_numbers` recomputes them for the tests.

Model (Fossen 2021, eq. 8.1; body frame at the centre of buoyancy CO)::

    eta = [x, y, z, phi, theta, psi]   (NED position, zyx Euler angles)
    nu  = [u, v, w, p, q, r]           (velocities relative to the water)
    eta' = [R(Theta) nu_1 + (0, 0, w_c(t));  T(Theta) nu_2]
    M nu' = tau - C(nu) nu - d(nu) - g(eta),   nu' += (b_u, 0, 0, 0, b_q, 0)

* ``M = M_RB + M_A``; ``M_RB = H(r_bg)^T diag(m, m, m, I_x, I_y, I_z) H(r_bg)``
  (Fossen), ``M_A = -diag(X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot)``.
* ``C(nu) = m2c(M, nu)``: the full rigid-body and added-mass Coriolis matrix
  (``m2c`` is linear in ``M``). Fossen zeroes the added-mass Munk terms of
  pitch and yaw; they are *kept* here because the paper's eq. (2c) has the
  pitch Munk moment ``m_uw u w`` (and (2b) the ``m_u u q`` term, which is
  exactly the heave row of ``m2c``).
* ``d(nu)``: surge ``D11 e^{-3 U_r} u + 0.5 rho S C_D0 U_r u`` (Fossen's
  low-speed linear term and parasitic drag), sway ``D22 e^{-3 U_r} v`` plus
  Fossen's 20-strip cross-flow drag (sway and yaw), heave
  ``-Z_w w - Z_ww w|w|`` (Table 1, replacing Fossen's heave damping and hull
  lift), roll/pitch ``2 zeta omega M_ii`` (Fossen), yaw ``M66 / T_yaw``.
* ``g(eta) = gvect(W, B, theta, phi, r_bg, r_bb)``, ``W = B = m g`` (neutral,
  as Fossen and the paper's Section 2).
* ``tau``: propeller ``(1 - t_prop) T`` and roll torque ``k_Q T``; stern
  planes ``Z_s = -0.5 rho U_rv^2 A_s CL_s delta_s``, ``M_s = -x_s Z_s``, drag
  ``-0.5 rho U_rv^2 A_s CL_s delta_s^2``; rudder ``Y_r = -0.5 rho U_rh^2 A_r
  CL_r delta_r``, ``N_r = x_r Y_r`` and its drag (Fossen).
* Current: only the paper's vertical current ``w_c`` (NED, positive down),
  added to the depth rate as in the vertical plant (see
  :mod:`designer.simulate`).

Actuators: first-order lags (Fossen): fins ``T_delta = 0.1 s``, propeller
``T_n = 1 s`` (Fossen's rpm lag, applied here to the thrust), saturated
commands: fins ``+/-15 deg`` (Fossen), thrust within the bollard thrust at
Fossen's 1525 rpm.

Inner loops ("autopilots", evaluated inside the right-hand side, i.e. at the
plant rate, 1 ms RK4 stages; they use only u, p, q, r, phi, theta, psi and the
actuator states -- not w, which this vehicle cannot measure):

* pitch rate (stern planes): the moment ``M55 lambda_q (q_ref - q) + D55 q +
  g_5(eta)`` divided by the fin effectiveness ``x_s 0.5 rho u^2 A_s CL_s``
  (scheduled on the measured speed, floored at ``u_sched_min``). Without
  saturation and fin lag this is exactly eq. (18b), ``q' = lambda_q (q_ref -
  q) + b_q`` plus the unmodelled heave/Munk coupling; with the 0.1 s fin lag
  and ``lambda_q = 5`` the closed loop is ``0.1 s^2 + s + 5``: damping 0.71.
* surge (propeller): thrust ``(M11 lambda_s (u_ref - u) + drag(u)) / (1 -
  t_prop)`` with ``lambda_s = min(lambda_u, 1 / (2 T_n))``: the 1 s propeller
  lag limits the surge bandwidth to 0.5 1/s at damping 0.71 (lambda_u = 5 of
  the vertical plant is not reachable; the stability analysis needs only
  ``lambda_critical ~ 0.15`` 1/s).
* heading (rudder): ``psi -> 0`` with the yaw moment ``M66 (-w_psi^2 psi -
  2 z_psi w_psi r) + D66 r`` (critically damped, ``w_psi = 1`` rad/s).

State of the C core: ``[x, y, z, phi, theta, psi, u, v, w, p, q, r, delta_s,
delta_r, T]`` (15).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..config import Autopilot, Vehicle

#: Source of the REMUS 100 numbers (see the module docstring).
FOSSEN_REMUS100 = ("Fossen, PythonVehicleSimulator remus100.py @ 7e1db8ed "
                   "(cybergalactic/PythonVehicleSimulator)")

G_ACC = 9.81  # m/s^2, Fossen remus100.py (g = 9.81)
N_STRIPS = 20  # Fossen gnc.crossFlowDrag: n = 20 strips
NSTATE = 15


@dataclass(frozen=True)
class SixDofParams:
    """6-DOF parameters not in Table 1 (REMUS 100, Fossen; see the module doc).

    The vertical-plane terms m, X_udot, Z_wdot, Z_w, Z_ww come from the
    ``Vehicle`` passed to :func:`pack` (Table 1 or a Monte Carlo draw).
    """

    rho: float = 1026.0           # kg/m^3, Fossen: self.rho = 1026
    length: float = 1.6           # m, Fossen: self.L = 1.6
    diam: float = 0.19            # m, Fossen: self.diam = 0.19
    # Inertias about the CG: Fossen's spheroid m = 4/3 pi rho a b^2 = 31.03 kg,
    # Ix = 2/5 m b^2, Iy = Iz = 1/5 m (a^2 + b^2), a = L/2, b = diam/2.
    I_x: float = 0.112016         # kg m^2, Fossen: Ix = (2/5) m b^2
    I_y: float = 4.027769         # kg m^2, Fossen: Iy = (1/5) m (a^2 + b^2)
    I_z: float = 4.027769         # kg m^2, Fossen: Iz = Iy
    # Added masses not in Table 1 (Fossen: MA = diag(m k1, m k2, m k2, r44 Ix,
    # k' Iy, k' Iy), Lamb's k-factors of the spheroid: k2 = 0.94870,
    # k' = 0.85065, r44 = 0.3).
    Y_vdot: float = -29.437637    # kg, Fossen: -m k2
    K_pdot: float = -0.033605     # kg m^2, Fossen: -r44 Ix
    M_qdot: float = -3.426210     # kg m^2, Fossen: -k' Iy (design notes, item 13: -3.43)
    N_rdot: float = -3.426210     # kg m^2, Fossen: -k' Iy
    # Centres: CG below the CO (BG), CB at the CO.
    z_g: float = 0.02             # m, Fossen: r_bg = [0, 0, 0.02]
    z_b: float = 0.0              # m, Fossen: r_bb = [0, 0, 0]
    # Damping (Fossen's low-speed linear damping matrix parameters).
    T_surge: float = 20.0         # s, Fossen: T_surge = 20 (times e^{-3 U_r})
    T_sway: float = 20.0          # s, Fossen: T_sway = 20 (times e^{-3 U_r})
    zeta_roll: float = 0.3        # Fossen: zeta_roll = 0.3
    zeta_pitch: float = 0.8       # Fossen: zeta_pitch = 0.8
    T_yaw: float = 1.0            # s, Fossen: T_yaw = 1
    C_d: float = 0.42             # Fossen: Cd = 0.42 (Allen et al. 2000); C_D0 = Cd pi b^2 / S
    C_d_2d: float = 1.1977288     # Fossen: Hoerner(diam, diam) (cross-flow, B/2T = 0.5)
    # Fins (Fossen: S_fin = 0.00665 m^2, A = 2 S_fin; x = -a).
    A_s: float = 0.0133           # m^2, Fossen: A_s = 2 * S_fin
    CL_s: float = 0.7             # Fossen: CL_delta_s = 0.7
    x_s: float = -0.8             # m, Fossen: x_s = -a
    A_r: float = 0.0133           # m^2, Fossen: A_r = 2 * S_fin
    CL_r: float = 0.5             # Fossen: CL_delta_r = 0.5
    x_r: float = -0.8             # m, Fossen: x_r = -a
    delta_max_deg: float = 15.0   # deg, Fossen: deltaMax_s = deltaMax_r = 15 deg
    T_delta: float = 0.1          # s, Fossen: T_delta = 0.1
    # Propeller (Fossen: D = 0.14 m, KT_0 = 0.4566, KQ_0 = 0.0700, nMax = 1525
    # rpm, t_prop = 0.1, T_n = 1 s, roll torque K_prop / 10).
    t_prop: float = 0.1           # Fossen: thrust deduction t_prop = 0.1
    T_n: float = 1.0              # s, Fossen: T_n = 1 (propeller lag)
    thrust_max: float = 116.26    # N, rho D^4 KT_0 (1525/60)^2 (bollard, Fossen's model)
    k_Q: float = 0.0021463        # m, roll torque per thrust: (KQ_0 D / KT_0) / 10 (Fossen)
    # Inner loops (this module; see the module docstring).
    omega_psi: float = 1.0        # rad/s, heading loop natural frequency
    zeta_psi: float = 1.0         # heading loop damping ratio
    u_sched_min: float = 0.2      # m/s, floor of the speed used to schedule the fin gains
    # Scale of both fin areas (1 = Fossen's REMUS 100 fins). Not a source
    # value: a deliberate knob for studying actuator authority (see README).
    fin_area_scale: float = 1.0
    # Fraction of the stern-plane lift that acts in heave (1 = Fossen's fins:
    # the lift Z_s at x_s gives the moment -x_s Z_s *and* the heave force Z_s).
    # 0 reproduces the paper's eq. (2b), "no actuated force in Z_B": the
    # stern planes then give a pure pitch moment. A study knob, not a source value.
    fin_heave_force: float = 1.0

    @classmethod
    def paper_assumptions(cls) -> SixDofParams:
        """REMUS 100 with the paper's inner-loop assumptions made true (README):

        * stern planes give a pure pitch moment (``fin_heave_force = 0``, the
          paper's eq. 2b: no actuated force in Z_B);
        * fins 30 times Fossen's area (``fin_area_scale = 30``): at 0.5 m/s the
          REMUS fins give at most 0.25 N m, against ``W BG = 5.9`` N m of
          restoring moment per radian of pitch -- they can hold about 2.4 deg;
        * propeller lag ``T_n = 0.1 s`` (Fossen: 1 s), so the surge loop gets
          ``lambda_s = min(lambda_u, 5) = 5`` 1/s, the vertical plant's ``lambda_u``.

        Everything else is the REMUS 100 set.
        """
        return cls(fin_area_scale=30.0, fin_heave_force=0.0, T_n=0.1)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first bad field."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not math.isfinite(v):
                raise ValueError(f"sixdof.{f.name}: must be finite, got {v!r}")
        for name in ("rho", "length", "diam", "I_x", "I_y", "I_z", "T_surge", "T_sway",
                     "T_yaw", "A_s", "A_r", "CL_s", "CL_r", "delta_max_deg", "T_delta",
                     "T_n", "thrust_max", "omega_psi", "zeta_psi", "u_sched_min",
                     "fin_area_scale"):
            if not getattr(self, name) > 0:
                raise ValueError(f"sixdof.{name}: must be > 0, got {getattr(self, name)!r}")
        if not 0.0 <= self.fin_heave_force <= 1.0:
            raise ValueError(f"sixdof.fin_heave_force: must be in [0, 1], got "
                             f"{self.fin_heave_force!r}")
        if not self.z_g - self.z_b > 0:
            raise ValueError("sixdof.z_g: BG = z_g - z_b must be > 0 (Fossen's roll and "
                             "pitch damping are set from omega = sqrt(W BG / M_ii))")


def fossen_remus100_numbers(rho: float = 1026.0, length: float = 1.6,
                            diam: float = 0.19) -> dict[str, float]:
    """Fossen's formulas (remus100.py and gnc.py), evaluated: the check of the defaults."""
    a, b = length / 2.0, diam / 2.0
    m = 4.0 / 3.0 * math.pi * rho * a * b * b
    ix = 0.4 * m * b * b
    iy = 0.2 * m * (a * a + b * b)
    e = math.sqrt(1.0 - (b / a) ** 2)
    lg = math.log((1.0 + e) / (1.0 - e))
    alpha0 = (2.0 * (1.0 - e * e) / e ** 3) * (0.5 * lg - e)
    beta0 = 1.0 / e ** 2 - (1.0 - e * e) / (2.0 * e ** 3) * lg
    k2 = beta0 / (2.0 - beta0)
    kp = e ** 4 * (beta0 - alpha0) / ((2.0 - e * e) * (2.0 * e * e - (2.0 - e * e)
                                                         * (beta0 - alpha0)))
    hoerner_x = (0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585, 0.6464,
                 0.8336)
    hoerner_y = (1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836, 0.9986,
                 0.8796)
    d_prop, kt0, kq0 = 0.14, 0.4566, 0.0700
    n_rps = 1525.0 / 60.0
    return {
        "mass": m, "I_x": ix, "I_y": iy, "I_z": iy, "Y_vdot": -m * k2, "K_pdot": -0.3 * ix,
        "M_qdot": -kp * iy, "N_rdot": -kp * iy,
        "C_d_2d": float(np.interp(diam / (2.0 * diam), hoerner_x, hoerner_y)),
        "thrust_max": rho * d_prop ** 4 * kt0 * n_rps ** 2, "k_Q": kq0 * d_prop / kt0 / 10.0,
    }


# ------------------------------------------------------------------ packing

_SCALARS = (
    "W", "B", "xg", "yg", "zg", "xb", "yb", "zb", "rho",
    "D11", "D22", "D44", "D55", "D66", "X_drag", "Z_w", "Z_ww",
    "cf_L", "cf_T", "cf_Cd", "As", "CLs", "xs", "Ar", "CLr", "xr", "delta_max", "T_delta",
    "t_prop", "T_n", "T_max", "T_min", "k_Q",
    "lam_q", "lam_s", "w_psi", "z_psi", "u_sched_min", "fin_heave",
)
#: Layout of the packed 6-DOF parameter vector (C core: ``P_sd_<name>``).
SD_FIELDS = (tuple(f"M{i}{j}" for i in range(6) for j in range(6))
             + tuple(f"Mi{i}{j}" for i in range(6) for j in range(6)) + _SCALARS)
SD = {name: i for i, name in enumerate(SD_FIELDS)}


def _smtrx(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def mass_matrix(params: SixDofParams, vehicle: Vehicle) -> np.ndarray:
    """``M = H(r_bg)^T diag(m, m, m, Ix, Iy, Iz) H(r_bg) + M_A`` (6 x 6, at the CO)."""
    m = vehicle.mass
    r_bg = np.array([0.0, 0.0, params.z_g])
    H = np.eye(6)
    H[0:3, 3:6] = _smtrx(r_bg).T
    mrb = H.T @ np.diag([m, m, m, params.I_x, params.I_y, params.I_z]) @ H
    ma = -np.diag([vehicle.X_udot, params.Y_vdot, vehicle.Z_wdot, params.K_pdot,
                   params.M_qdot, params.N_rdot])
    out: np.ndarray = mrb + ma
    return out


def surge_bandwidth(params: SixDofParams, autopilot: Autopilot) -> float:
    """``lambda_s = min(lambda_u, 1 / (2 T_n))`` (damping 0.71 with the propeller lag)."""
    return min(autopilot.lambda_u, 1.0 / (2.0 * params.T_n))


def pack(params: SixDofParams, vehicle: Vehicle, autopilot: Autopilot) -> np.ndarray:
    """The parameter vector of the 6-DOF right-hand side (layout :data:`SD_FIELDS`)."""
    params.validate()
    M = mass_matrix(params, vehicle)
    Minv = np.linalg.inv(M)
    W = vehicle.mass * G_ACC
    B = W
    bg = params.z_g - params.z_b
    w_roll = math.sqrt(W * bg / M[3, 3])
    w_pitch = math.sqrt(W * bg / M[4, 4])
    b = params.diam / 2.0
    S = 0.7 * params.length * params.diam         # Fossen: S = 0.7 L diam
    cd0 = params.C_d * math.pi * b * b / S        # Fossen: CD_0 = Cd pi b^2 / S
    vals = {
        "W": W, "B": B, "xg": 0.0, "yg": 0.0, "zg": params.z_g, "xb": 0.0, "yb": 0.0,
        "zb": params.z_b, "rho": params.rho,
        "D11": M[0, 0] / params.T_surge, "D22": M[1, 1] / params.T_sway,
        "D44": M[3, 3] * 2.0 * params.zeta_roll * w_roll,
        "D55": M[4, 4] * 2.0 * params.zeta_pitch * w_pitch,
        "D66": M[5, 5] / params.T_yaw,
        "X_drag": 0.5 * params.rho * S * cd0, "Z_w": vehicle.Z_w, "Z_ww": vehicle.Z_ww,
        "cf_L": params.length, "cf_T": params.diam, "cf_Cd": params.C_d_2d,
        "As": params.A_s * params.fin_area_scale, "CLs": params.CL_s, "xs": params.x_s,
        "Ar": params.A_r * params.fin_area_scale, "CLr": params.CL_r, "xr": params.x_r,
        "delta_max": math.radians(params.delta_max_deg), "T_delta": params.T_delta,
        "t_prop": params.t_prop, "T_n": params.T_n, "T_max": params.thrust_max,
        "T_min": -params.thrust_max, "k_Q": params.k_Q,
        "lam_q": autopilot.lambda_q, "lam_s": surge_bandwidth(params, autopilot),
        "w_psi": params.omega_psi, "z_psi": params.zeta_psi,
        "u_sched_min": params.u_sched_min, "fin_heave": params.fin_heave_force,
    }
    out = np.zeros(len(SD_FIELDS))
    out[:36] = M.ravel()
    out[36:72] = Minv.ravel()
    for name in _SCALARS:
        out[SD[name]] = float(vals[name])
    return out


# ------------------------------------------------- right-hand side (numpy)


def _sat(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


def autopilot_commands(p: np.ndarray, s: np.ndarray, u_ref: float, q_ref: float
                       ) -> tuple[float, float, float]:
    """Inner-loop commands ``(delta_s_c, delta_r_c, T_c)`` (saturated), as in the C core."""
    phi, th, psi = s[3], s[4], s[5]
    u, q, r = s[6], s[10], s[11]
    M = p[:36].reshape(6, 6)
    rho = p[SD["rho"]]
    us = max(abs(u), p[SD["u_sched_min"]])
    dyn = 0.5 * rho * us * us
    # pitch: the restoring moment g_5 of gvect
    g5 = ((p[SD["zg"]] * p[SD["W"]] - p[SD["zb"]] * p[SD["B"]]) * math.sin(th)
          + (p[SD["xg"]] * p[SD["W"]] - p[SD["xb"]] * p[SD["B"]]) * math.cos(th) * math.cos(phi))
    m_req = M[4, 4] * p[SD["lam_q"]] * (q_ref - q) + p[SD["D55"]] * q + g5
    m_delta = p[SD["xs"]] * dyn * p[SD["As"]] * p[SD["CLs"]]
    ds_c = _sat(m_req / m_delta, p[SD["delta_max"]])
    # heading: psi -> 0
    e_psi = math.remainder(psi, 2.0 * math.pi)
    wp, zp = p[SD["w_psi"]], p[SD["z_psi"]]
    n_req = M[5, 5] * (-wp * wp * e_psi - 2.0 * zp * wp * r) + p[SD["D66"]] * r
    n_delta = -p[SD["xr"]] * dyn * p[SD["Ar"]] * p[SD["CLr"]]
    dr_c = _sat(n_req / n_delta, p[SD["delta_max"]])
    # surge
    drag = (p[SD["D11"]] * math.exp(-3.0 * abs(u)) * u + p[SD["X_drag"]] * abs(u) * u)
    t_c = (M[0, 0] * p[SD["lam_s"]] * (u_ref - u) + drag) / (1.0 - p[SD["t_prop"]])
    t_c = min(max(t_c, p[SD["T_min"]]), p[SD["T_max"]])
    return ds_c, dr_c, t_c


def rhs(p: np.ndarray, s: np.ndarray, u_ref: float, q_ref: float,
        d: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0)) -> np.ndarray:
    """``ds/dt`` of the 15-state 6-DOF plant with its inner loops (matches ``sim_sixdof_rhs``).

    ``p`` from :func:`pack`; ``d = (b_u, b_q, w_c)``.
    """
    s = np.asarray(s, dtype=float)
    phi, th, psi = s[3], s[4], s[5]
    nu = s[6:12]
    u, v, w, pp, q, r = nu
    ds_, dr_, thrust = s[12], s[13], s[14]
    M = p[:36].reshape(6, 6)
    Minv = p[36:72].reshape(6, 6)
    rho = p[SD["rho"]]
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(th), math.sin(th)
    cps, sps = math.cos(psi), math.sin(psi)
    R = np.array([[cps * cth, -sps * cph + cps * sth * sph, sps * sph + cps * cph * sth],
                  [sps * cth, cps * cph + sph * sth * sps, -cps * sph + sth * sps * cph],
                  [-sth, cth * sph, cth * cph]])
    T = np.array([[1.0, sph * sth / cth, cph * sth / cth], [0.0, cph, -sph],
                  [0.0, sph / cth, cph / cth]])
    out = np.zeros(NSTATE)
    out[0:3] = R @ nu[0:3]
    out[2] += d[2]
    out[3:6] = T @ nu[3:6]
    # Coriolis (m2c of the full M)
    Ms = 0.5 * (M + M.T)
    a1 = Ms[0:3, 0:3] @ nu[0:3] + Ms[0:3, 3:6] @ nu[3:6]
    a2 = Ms[3:6, 0:3] @ nu[0:3] + Ms[3:6, 3:6] @ nu[3:6]
    # C(nu) nu = [nu_2 x a_1; nu_1 x a_1 + nu_2 x a_2] (m2c)
    cnu = np.concatenate([np.cross(nu[3:6], a1), np.cross(nu[0:3], a1) + np.cross(nu[3:6], a2)])
    # damping
    U_r = math.sqrt(u * u + v * v + w * w)
    ex = math.exp(-3.0 * U_r)
    dmp = np.array([
        p[SD["D11"]] * ex * u + p[SD["X_drag"]] * U_r * u,
        p[SD["D22"]] * ex * v,
        -p[SD["Z_w"]] * w - p[SD["Z_ww"]] * w * abs(w),
        p[SD["D44"]] * pp,
        p[SD["D55"]] * q,
        p[SD["D66"]] * r,
    ])
    # cross-flow drag (Fossen gnc.crossFlowDrag, midpoint strips)
    L, Tdr, cd = p[SD["cf_L"]], p[SD["cf_T"]], p[SD["cf_Cd"]]
    dx = L / N_STRIPS
    yh = nh = 0.0
    for i in range(N_STRIPS):
        xl = -0.5 * L + 0.5 * dx + i * dx
        vr = v + xl * r
        ucf = abs(vr) * vr
        yh -= 0.5 * rho * Tdr * cd * ucf * dx
        nh -= 0.5 * rho * Tdr * cd * xl * ucf * dx
    # restoring (gvect)
    W, B = p[SD["W"]], p[SD["B"]]
    xg, yg, zg = p[SD["xg"]], p[SD["yg"]], p[SD["zg"]]
    xb, yb, zb = p[SD["xb"]], p[SD["yb"]], p[SD["zb"]]
    g = np.array([
        (W - B) * sth,
        -(W - B) * cth * sph,
        -(W - B) * cth * cph,
        -(yg * W - yb * B) * cth * cph + (zg * W - zb * B) * cth * sph,
        (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cph,
        -(xg * W - xb * B) * cth * sph - (yg * W - yb * B) * sth,
    ])
    # fins and propeller
    urv2 = u * u + w * w
    urh2 = u * u + v * v
    ks = 0.5 * rho * urv2 * p[SD["As"]] * p[SD["CLs"]]
    kr = 0.5 * rho * urh2 * p[SD["Ar"]] * p[SD["CLr"]]
    z_s = -ks * ds_
    y_r = -kr * dr_
    tau = np.array([
        (1.0 - p[SD["t_prop"]]) * thrust - kr * dr_ * dr_ - ks * ds_ * ds_,
        y_r + yh,
        p[SD["fin_heave"]] * z_s,
        p[SD["k_Q"]] * thrust,
        -p[SD["xs"]] * z_s,
        p[SD["xr"]] * y_r + nh,
    ])
    out[6:12] = Minv @ (tau - cnu - dmp - g)
    out[6] += d[0]
    out[10] += d[1]
    ds_c, dr_c, t_c = autopilot_commands(p, s, u_ref, q_ref)
    out[12] = (ds_c - ds_) / p[SD["T_delta"]]
    out[13] = (dr_c - dr_) / p[SD["T_delta"]]
    out[14] = (t_c - thrust) / p[SD["T_n"]]
    return out


def trim_state(p: np.ndarray, x0: float, z0: float, theta0: float, u0: float, w0: float,
               q0: float) -> np.ndarray:
    """Initial 15-state: level wings, ``psi = 0``, actuators at their (saturated) commands."""
    s = np.zeros(NSTATE)
    s[0], s[2], s[4], s[6], s[8], s[10] = x0, z0, theta0, u0, w0, q0
    ds_c, dr_c, t_c = autopilot_commands(p, s, u0, q0)
    s[12], s[13], s[14] = ds_c, dr_c, t_c
    return s
