"""The Python reference of the generated C controller (:class:`ReferenceController`) on
:func:`.params.controller_params`'s plain data, the one source it shares with the C
templates (:mod:`codegen.render`).

:class:`ReferenceController` runs, step for step and in the same order of
floating-point operations, what ``bf_step`` of ``bf_controller.c`` runs, so
that the double build agrees with it to rounding (about 1e-15 relative; the
tests allow 1e-12). It uses only :mod:`math` and :mod:`numpy`, never CasADi.

The discrete-time controller (one call per control period ``dt``)
------------------------------------------------------------------
Signals: ``depth`` (m, positive down), ``altitude`` (m above the seabed),
``altitude_fresh``. The controller's depth channel is ``z_c = depth + h_d``
(design notes, Conventions: after eq. 7 ``z`` means ``z + h_d``) and its seabed channel is
``z_s = depth + altitude``.

1. Depth is valid iff finite and ``|depth| <= depth_max``. If not, the vehicle
   observer runs open loop for this period (its depth innovation is zero),
   which is the same as measuring the predicted ``eta_z+ - h_d``; flag
   ``DEPTH_INVALID``.
2. Vehicle observer, eq. (11a) by backward Euler (Section 5):
   ``G(e) = e - eta1 - dt (f_p(e, q_prev) - l1 (z_c - e_z)) = 0`` solved by
   ``newton_steps`` Newton steps from ``e = eta1`` with the exact Jacobian
   ``I - dt (df_p/de + l1 [1 0 0])`` (3x3 Gaussian elimination with partial
   pivoting). ``q_prev`` is the previous output. The pitch estimate is
   clamped to ``+/- theta_est_max`` (80 deg) after every Newton step, so that
   ``1/cos`` stays bounded.
3. Altitude is valid iff fresh, finite and ``0 < altitude <= altitude_max``.
   A valid sample sets the held seabed depth ``z_s = depth + altitude``
   (``depth`` being the predicted one if the depth was invalid). Without one
   the last valid ``z_s`` is kept: the seabed does not move with the vehicle,
   the altitude does, so holding the altitude would drag the seabed estimate
   along with every depth change between altimeter pings; holding ``z_s``
   keeps the seabed where it was last seen (zero-order hold of the seabed
   channel, which is what the observer (11b) integrates).
4. Seabed observer, eq. (11b) by backward Euler:
   ``eta2+ = M2 eta2 + m2 z_s`` with ``M2 = inv(I - dt (S + l2 F))`` and
   ``m2 = -dt M2 l2``, evaluated in the algebraically identical innovation
   form ``eta2+ = eta2 + (dt M2 S) eta2 + m2 (z_s - F eta2)``, which never
   subtracts two large depths (it matters in single precision).
5. Any state non-finite or beyond ``state_max``: re-initialise from the last
   valid depth and the held seabed depth (``bf_init``), flag ``REINIT``.
6. Depth-like states (``eta_z``, ``xi_0``, held ``z_s``) are stored relative to
   ``z_ref`` (set by ``init``, moved to the estimated depth when that is more than
   ``recenter_m`` away): in float it keeps the observers' rounding at metres.
7. Law: ``pi_z = F eta2``; ``(pi_w, pi_theta, alpha_q) = table(eta2[1:])``;
   ``q_r = alpha_q + K (eta1 - [pi_z, pi_w, pi_theta])`` (eq. 11c);
   ``u_r = (V_d - eta_w sin eta_theta) / cos eta_theta`` (eq. 13).
8. Safety layer (``[safety]`` of the configuration), which leaves the law
   untouched near the target:
   - the depth error ``eta_z - pi_z`` fed to ``K`` is bounded by ``e_max``
     (far from the target the vehicle glides to it at a bounded pitch);
   - altitude floor: if ``eta_z - z_s - floor_m`` (the measured altitude
     deficit) exceeds that error, it replaces it (capped at ``5 e_max``);
   - off the table (the exo-state estimate clamped), the simpler law of
     Section 5 on the measured seabed: ``pi = [z_s, 0, 0]``, ``alpha_q = 0``;
   - altimeter innovation gate: a seabed depth more than ``gate_m`` from the
     last accepted one is rejected, unless ``gate_max_reject`` were rejected
     in a row; after ``outage_s`` without a valid altitude the law holds a
     depth ``outage_climb_m`` above the depth at the start of the outage, and
     the first valid sample afterwards re-seeds ``eta2``;
   - ``bf_step_range`` only, the capture governor (docs/capture.md): the table's
     feed-forward scaled by the confidence of the harmonic estimate, and the command
     part ``q_r - K_theta eta_theta`` low-passed at ``lambda_q``;
   - the clearance barrier (:mod:`.safety`, docs/clearance.md);
   - pitch envelope ``k_env (-theta_env - eta_theta) <= q_r <= k_env
     (theta_env - eta_theta)`` with ``theta_env = theta_max - margin``;
   then ``|q_r| <= q_max``, ``|u_r| <= u_max``; a final guard replaces
   anything still out of range (NaN) by ``q_r = 0``, ``u_r = V_d``.

The echo-sounder path (``bf_init_range`` / ``bf_step_range``, :meth:`init_range`,
:meth:`step_range`; design notes, item 15) shares steps 1, 2 and 5 to 8 and replaces 3 and
4: the depth and the pitch used (the AHRS's, else ``eta_theta``) enter a history of ``hist``
periods; the exo-state and its covariance are predicted by ``Phi``, ``exp(S dt)`` damped by
the seabed model's reversion (docs/seabed-model.md); a valid range (finite,
``0 < r < range_max``) is dated back by its latency, placed at ``d`` ahead and depth
``z_p + r cos(phi)`` (:mod:`bottomfollow.designer.design.range_observer`), gated at
``max(gate_m, gate_sigmas sqrt(s + gl^2))`` (``gl`` its dating error), its variance
inflated to ``(nu / gate_sigmas)^2`` beyond the statistical gate unless the echo before was
as far off on the same side, and used in a Kalman update whose correction is spread over
the interval since the last accepted sample; ``BF_MODEL_RUN`` echoes gated in a row that
agree with each other re-seed the estimator on the last (the model test,
docs/seabed-model.md); the altitude floor acts on ``F eta2`` less ``floor_sigmas`` standard
deviations; the clearance barrier (:mod:`.safety`) ends the law of both paths.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import law, seabed, vehicle
from .params import STATE_MEMBERS, controller_params, member_length
from .table import ReferenceTable

__all__ = ["ReferenceController", "ReferenceTable"]


#: :data:`STATE_MEMBERS` whose attribute has another name here.
_ATTR = {"hist": "hist_buf"}


class ReferenceController:
    """Python reference of the generated C controller (``bf_init``/``bf_step``).

    Depths are held relative to a reference depth ``z_ref`` (m), which follows
    the vehicle in steps of at least ``recenter_m``: the observers then work
    on numbers of a few metres, so single-precision rounding does not grow
    with the depth (at 50 m a float ulp is 4e-6 m, and ``q_ref`` sees it
    through ``K_z``). The frame is exact bookkeeping: every output and every
    absolute estimate (:attr:`state`) is the same as without it, up to
    rounding.

    Parameters
    ----------
    params : dict
        From :func:`controller_params`.

    Attributes
    ----------
    eta1 : list of 3 floats
        Vehicle-state estimate ``[eta_z - z_ref (m), eta_w (m/s), eta_theta
        (rad)]``; ``eta_z`` is the controller's depth channel, depth + ``h_d``.
    eta2 : list of 2N+1 floats
        Exo-state estimate ``[xi_0 - z_ref (m), xi_1 .. xi_2N (m)]``.
    z_ref : float
        Reference depth (m) of ``eta1[0]``, ``eta2[0]`` and ``z_s_hold``.
    q_prev : float
        Previous output ``q_ref`` (rad/s), used by the vehicle observer.
    z_s_hold : float
        Held seabed depth ``depth + altitude - z_ref`` of the last valid sample (m).
    depth_last : float
        Last valid depth (m, absolute), used for re-initialisation.
    alt_age_steps : int
        Control periods since the last valid altitude (saturating).
    """

    #: Field names of :meth:`snapshot`, as the members of ``struct bf_controller``.
    STATE_FIELDS = tuple(m[0] for m in STATE_MEMBERS)

    # the step's parts, one module each (:mod:`.vehicle`, :mod:`.seabed`, :mod:`.law`)
    _observer1 = vehicle.observer1
    _bounded = vehicle.bounded
    _age = vehicle.age
    _front = vehicle.front
    _gate = vehicle.gate
    _accept = vehicle.accept
    _no_sample = vehicle.no_sample
    _outage = vehicle.outage
    _range_ok = seabed.range_ok
    _pitch_ok = seabed.pitch_ok
    _answer = seabed.answer
    _row = seabed.row
    _slope = seabed.slope
    _kf_predict = seabed.kf_predict
    _kf_update = seabed.kf_update
    _p_reset = seabed.p_reset
    _spread = seabed.spread
    _model_test = seabed.model_test
    _reseed = seabed.reseed
    _back = law.back
    _law = law.law

    def __init__(self, params: dict[str, Any]) -> None:
        p = params
        self.params = params
        self.n_xi = int(p["n_xi"])
        self.dt = float(p["dt"])
        self.newton_steps = int(p["newton_steps"])
        self.V_d = float(p["V_d"])
        self.h_d = float(p["h_d"])
        self.fp_p = [float(v) for v in p["fp_p"]]
        self.K = [float(v) for v in p["K"]]
        self.l1 = [float(v) for v in p["l1"]]
        self.F = [float(v) for v in p["F"]]
        self.m2 = [float(v) for v in p["m2"]]
        self.dtM2S = [[float(v) for v in row] for row in p["dtM2S"]]
        self.u_max = float(p["u_max"])
        self.q_max = float(p["q_max"])
        self.theta_max = float(p["theta_max"])
        self.theta_env = float(p["theta_env"])
        self.theta_env_ahrs = float(p["theta_env_ahrs"])
        self.e_max = float(p["e_max"])
        self.gate_m = float(p["gate_m"])
        self.gate_max_reject = int(p["gate_max_reject"])
        self.outage_climb_m = float(p["outage_climb_m"])
        self.floor_m = float(p["floor_m"])
        self.k_env = float(p["k_env"])
        self.theta_est_max = float(p["theta_est_max"])
        self.altitude_max = float(p["altitude_max"])
        self.depth_max = float(p["depth_max"])
        self.state_max = float(p["state_max"])
        self.recenter_m = float(p["recenter_m"])
        self.outage_steps = int(p["alt_outage_steps"])
        self.age_cap = int(p["alt_age_cap"])
        self.flags = dict(p["flags"])
        self.table = ReferenceTable(p["table"])
        pl = p["plane"]
        self.plane_reach = float(pl["reach"])
        self.plane_nodes = [float(v) for v in pl["nodes"]]
        self.plane_weights = [float(v) for v in pl["weights"]]
        self.plane_tol = float(pl["tol"])
        self.plane_values = [[float(v) for v in row] for row in pl["values"]]
        r = p["range"]
        self.r_vertical = bool(r["vertical"])
        self.r_mount = float(r["mount"])
        self.r_half = float(r["half_beam"])
        self.r_max, self.r_keep = float(r["range_max"]), float(r["keep"])
        self.r_two_over_c = float(r["two_over_c"])
        self.r_delay = float(r["delay"])
        self.hist = int(r["hist"])
        self.Phi = [[float(v) for v in row] for row in r["Phi"]]
        self.q_dt = [float(v) for v in r["q_dt"]]
        self.p0 = [float(v) for v in r["p0"]]
        self.Omega = [float(v) for v in r["Omega"]]
        self.damp_m = float(r["damp_m"])
        self.sigma0 = float(r["sigma0"])
        self.sigma_rel = float(r["sigma_rel"])
        self.floor_sigmas = float(r["floor_sigmas"])
        self.gate_sigmas = float(r["gate_sigmas"])
        self.p_min = float(r["p_min"])
        self.n_kf = int(r["n_kf"])
        self.corr = [0.0] * self.n_kf
        self.corr_left = 0
        self.sigma_pitch = float(r["sigma_pitch"])
        self.rot_dt = [float(v) for v in r["rot_dt"]]
        self.speed_p0 = float(r["speed_p0"])
        self.speed_q_dt = float(r["speed_q_dt"])
        self.speed_max = float(r["speed_max"])
        self.r_lobe = float(r["sidelobe"])
        self.lobe_reach = float(r["lobe_reach"])
        self.tracker = bool(r["tracker"])
        self.trk_shrink2 = float(r["trk_shrink2"])
        self.nu_last = 0.0
        self.captured = 0
        self.spread_max, self.amp_max = int(r["spread_max"]), float(r["amp_max"])
        cl = p["clearance"]
        self.clr_m = float(cl["clearance_m"])
        self.clr_theta0 = float(cl["theta0"])
        self.clr_inv_dth = float(cl["inv_dtheta"])
        self.clr_loss = [[float(v) for v in row] for row in cl["loss"]]
        self.clr_n = len(self.clr_loss[0])
        self.clr_ns = len(self.clr_loss)
        self.clr_slope = float(cl["slope_max"])
        self.clr_slope0 = float(cl["slope0"])
        self.clr_inv_ds = float(cl["inv_dslope"])
        self.clr_rise = float(cl["rise_per_step"])
        self.clr_top, self.clr_band = float(cl["slope_top"]), float(cl["band_m"])
        self.clr_lat_rise = float(cl["lat_rise"])
        self.clr_lat = float(cl["latency_margin_s"])
        self.clr_gain = float(cl["gain"])
        cap = p["capture"]
        mt = p["model"]
        self.model_run = int(mt["run"])
        self.run_n = 0
        self.run_nu = 0.0
        self.run_age0 = 0
        self.rough_len = float(r["rough_len"])
        self.lat_sigma = float(r["lat_sigma"])
        self.cap_k2 = float(cap["k2"])
        self.cmd_a = float(cap["cmd_a"])
        self.q_cmd = 0.0
        self.spd = 0.0
        self.p_xs = [0.0] * self.n_kf
        self.p_ss = 0.0

        self.P = [0.0] * (self.n_kf * self.n_kf)
        self.hist_buf = [0.0] * (2 * self.hist)
        self.hist_head = 0
        self.eta1 = [0.0, 0.0, 0.0]
        self.eta2 = [0.0] * self.n_kf
        self.z_ref = 0.0
        self.q_prev = 0.0
        self.z_s_hold = 0.0
        self.depth_last = 0.0
        self.alt_age_steps = 0
        self.z_hold = 0.0
        self.reject_count = 0
        self.outage_active = 0
        self.init(0.0, math.nan)

    @classmethod
    def from_design(cls, design: Any) -> ReferenceController:
        """Build from a :class:`designer.design.Design`."""
        return cls(controller_params(design))

    # -------------------------------------------------------------- state

    @property
    def state(self) -> np.ndarray:
        """Absolute ``[eta1, eta2]`` (m, m/s, rad), length ``3 + 2N + 1``, as ``bf_get_state``."""
        out = self.eta1 + self.eta2[:self.n_xi]
        out[0] = self.eta1[0] + self.z_ref
        out[3] = self.eta2[0] + self.z_ref
        return np.array(out)

    @property
    def eta1_abs(self) -> list[float]:
        """Absolute vehicle estimate ``[eta_z (m, depth + h_d), eta_w (m/s), eta_theta (rad)]``."""
        return [self.eta1[0] + self.z_ref, self.eta1[1], self.eta1[2]]

    @property
    def eta2_abs(self) -> list[float]:
        """Absolute exo-state estimate ``[xi_0 (m), xi_1 .. xi_2N (m)]``."""
        return [self.eta2[0] + self.z_ref] + self.eta2[1:self.n_xi]

    def seabed_estimate(self) -> float:
        """The seabed observer's output ``F eta2`` as an absolute depth (m), as
        ``bf_seabed_estimate`` (same summation order: bitwise equal in double)."""
        fe = 0.0
        for i in range(self.n_xi):
            fe = fe + self.F[i] * self.eta2[i]
        return fe + self.z_ref

    def snapshot(self) -> dict[str, Any]:
        """The complete state, keyed like the members of ``struct bf_controller``
        (:data:`STATE_MEMBERS`: arrays as lists, scalars as numbers)."""
        out: dict[str, Any] = {}
        for name, _ctype, n, _doc in STATE_MEMBERS:
            v = getattr(self, _ATTR.get(name, name))
            out[name] = list(v) if n is not None else v
        return out

    def restore(self, snap: dict[str, Any]) -> None:
        """Set the complete state from :meth:`snapshot` output (or a C struct read).

        Raises
        ------
        ValueError
            If an array has the wrong length (nothing is set then).
        """
        new: dict[str, Any] = {}
        for name, ctype, n, _doc in STATE_MEMBERS:
            cast = int if ctype == "uint32_t" else float
            if n is None:
                new[name] = cast(snap[name])
                continue
            v = [cast(x) for x in snap[name]]
            if len(v) != member_length(n, self.n_kf, self.hist):
                raise ValueError(f"snapshot has the wrong dimensions of {name}")
            new[name] = v
        for name, v in new.items():
            setattr(self, _ATTR.get(name, name), v)

    def _depth_ok(self, depth: float) -> bool:
        return math.isfinite(depth) and abs(depth) <= self.depth_max

    def _alt_ok(self, altitude: float) -> bool:
        return math.isfinite(altitude) and 0.0 < altitude <= self.altitude_max

    def _reset(self) -> None:
        """Observers from ``depth_last`` and ``z_s_hold`` (as ``bf_reset`` in C)."""
        self.eta1 = [(self.depth_last - self.z_ref) + self.h_d, 0.0, 0.0]
        self.eta2 = [self.z_s_hold] + [0.0] * (self.n_kf - 1)
        self.q_prev = 0.0
        self.reject_count = 0
        self.outage_active = 0
        self.z_hold = self.eta1[0]
        self.q_cmd = 0.0
        self.spd = 0.0
        self._p_reset()
        self.hist_buf = [self.eta1[0] - self.h_d, 0.0] * self.hist
        self.hist_head = 0

    def init(self, depth: float, altitude: float) -> None:
        """Start the observers from the first measurements (``bf_init``).

        Parameters
        ----------
        depth : float
            Depth (m, positive down); NaN/Inf or beyond ``depth_max`` is taken as 0.
        altitude : float
            Altitude (m); if invalid the seabed is assumed ``h_d`` below the
            vehicle and the altitude age starts at the outage time.
        """
        depth = float(depth)
        altitude = float(altitude)
        d = depth if self._depth_ok(depth) else 0.0
        self.depth_last = d
        self.z_ref = d
        if self._alt_ok(altitude):
            self.z_s_hold = altitude
            self.alt_age_steps = 0
        else:
            self.z_s_hold = self.h_d
            self.alt_age_steps = self.outage_steps
        self._reset()

    # --------------------------------------------------------------- step

    def step(self, depth: float, altitude: float, fresh: int | bool) -> tuple[float, float, int]:
        """One control period (``bf_step``).

        Parameters
        ----------
        depth : float
            Depth (m, positive down), sampled every call.
        altitude : float
            Altitude above the seabed (m); used only if ``fresh``.
        fresh : int or bool
            Non-zero when ``altitude`` is a new altimeter sample.

        Returns
        -------
        u_ref : float
            Surge-speed reference (m/s), ``|u_ref| <= u_max``.
        q_ref : float
            Pitch-rate reference (rad/s), ``|q_ref| <= q_max``.
        flags : int
            Bit mask of :data:`FLAGS`.
        """
        depth = float(depth)
        altitude = float(altitude)
        fl = self.flags
        # 1., 2. depth and the vehicle observer
        flags, reinit, depth_used = self._front(depth)
        # 3. altitude: validity, innovation gate, outage
        if fresh and self._alt_ok(altitude):
            cand = depth_used + altitude
            in_outage = self.alt_age_steps > self.outage_steps
            if self._gate(abs(cand - self.z_s_hold), self.gate_m):
                flags |= fl["ALT_OUTLIER"]
            else:
                if in_outage:
                    self.eta2 = [cand] + [0.0] * (self.n_xi - 1) + self.eta2[self.n_xi:]
                self._accept(cand)
        else:
            flags |= self._no_sample(fresh)
        flags |= self._outage()
        # 4. seabed observer (innovation form of eta2+ = M2 eta2 + m2 z_s)
        if not reinit:
            eta2 = self.eta2
            n = self.n_xi
            fe = 0.0
            for i in range(n):
                fe = fe + self.F[i] * eta2[i]
            innov = self.z_s_hold - fe
            new = [0.0] * n
            for i in range(n):
                acc = 0.0
                row = self.dtM2S[i]
                for j in range(n):
                    acc = acc + row[j] * eta2[j]
                acc = acc + self.m2[i] * innov
                new[i] = eta2[i] + acc
            if self._bounded(new):
                self.eta2 = new + eta2[n:]
            else:
                reinit = True
        return self._back(flags, reinit, False, math.nan)

    # ------------------------------------------------------ echo-sounder path

    def init_range(self, depth: float, rng: float, pitch: float) -> None:
        """Start from the first raw range and the AHRS pitch (``bf_init_range``).

        Parameters
        ----------
        depth : float
            Depth (m).
        rng : float
            Range along the beam (m); invalid: as an invalid altitude in :meth:`init`.
        pitch : float
            AHRS pitch (rad, nose up); NaN: none (0 is assumed).
        """
        depth, rng, pitch = float(depth), float(rng), float(pitch)
        th = pitch if self._pitch_ok(pitch) else 0.0
        a = 0.0 if self.r_vertical else th + self.r_mount
        self.init(depth, rng * math.cos(self._answer(a, 0.0)) if self._range_ok(rng) else -1.0)
        self.hist_buf[1::2] = [th] * self.hist

    def step_range(self, depth: float, rng: float, fresh: int | bool, pitch: float
                   ) -> tuple[float, float, int]:
        """One control period with the raw range of the echo sounder (``bf_step_range``).

        Parameters
        ----------
        depth : float
            Depth (m, positive down), sampled every call.
        rng : float
            Range along the beam (m); used only if ``fresh``; 0, NaN or at/beyond the
            maximum range is no return.
        fresh : int or bool
            Non-zero when ``rng`` is a new sample.
        pitch : float
            AHRS pitch (rad, nose up); NaN: none (the estimate ``eta_theta`` is used).

        Returns
        -------
        u_ref, q_ref, flags
            As :meth:`step`.
        """
        depth, rng, pitch = float(depth), float(rng), float(pitch)
        fl = self.flags
        n = self.n_kf
        flags, reinit, depth_used = self._front(depth)
        head = self.hist_head + 1
        if head >= self.hist:
            head = 0
        self.hist_head = head
        self.hist_buf[2 * head] = depth_used
        self.hist_buf[2 * head + 1] = pitch if self._pitch_ok(pitch) else self.eta1[2]
        if not reinit:
            self._kf_predict()
            self._spread()
        if fresh and self._range_ok(rng):
            lat = self.r_delay + self.r_two_over_c * rng
            kf = lat / self.dt - 1.0e-6
            k = 0
            if kf >= float(self.hist - 1):
                k = self.hist - 1
            elif kf > 0.0:
                k = int(kf)
                if float(k) < kf:
                    k = k + 1
            idx = (head + self.hist - k) % self.hist
            back = (self.V_d + self.V_d * self.spd) * (self.dt * float(k))
            a = 0.0 if self.r_vertical else self.hist_buf[2 * idx + 1] + self.r_mount
            sl = self._slope(self.eta2, rng * math.sin(a) - back)
            phi = self._answer(a, sl)
            if self.r_half > 0.0:
                sl = self._slope(self.eta2, rng * math.sin(phi) - back)
                phi = self._answer(a, sl)
            sphi = math.sin(phi)
            cphi = math.cos(phi)
            d = rng * sphi - back
            zpt = self.hist_buf[2 * idx] + rng * cphi
            h = self._row(d)
            nu = zpt
            for i in range(n):
                nu = nu - h[i] * (self.eta2[i] + self.corr[i] if self.corr_left > 0
                                  else self.eta2[i])
            sig = self.sigma0 + self.sigma_rel * rng
            lev = rng * (abs(sphi) + abs(sl) * cphi)  # m per rad of direction
            gp = lev * self.sigma_pitch
            lob = 0.0
            if self.r_lobe > 0.0:
                for psi in (a - self.r_lobe, a + self.r_lobe):
                    nrm = -math.atan(self._slope(self.eta2, rng * math.sin(psi) - back))
                    if abs(psi - nrm) <= self.lobe_reach:
                        dz = rng * (math.cos(psi) - cphi) \
                            - sl * (rng * (math.sin(psi) - sphi))
                        if abs(dz) > lob:
                            lob = abs(dz)
            s = sig * sig + gp * gp + lob * lob
            ph = [0.0] * n
            pd = 0.0
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc = acc + self.P[i * n + j] * h[j]
                ph[i] = acc
                s = s + h[i] * acc
                pd = pd + self.p_xs[i] * h[i]
            # the echo's dating error: the latency may be off the design's within
            # safety.latency_margin_s, over which the pitch turns at q_prev and the
            # vehicle moves V_d
            gl = (lev * abs(self.q_prev) + self.V_d * abs(sl)) * self.lat_sigma
            glat = self.gate_sigmas * math.sqrt(s + gl * gl)
            gate = glat if glat > self.gate_m else self.gate_m
            in_outage = self.alt_age_steps > self.outage_steps
            if self._gate(abs(nu), gate):
                flags |= fl["ALT_OUTLIER"]
                if self._model_test(nu, gate):
                    self._reseed(zpt)
                    self._accept(zpt)
                    flags |= fl["MODEL_RESET"]
                elif self.run_n >= 2 and nu < self.nu_last:
                    # a shallower seabed that two gated echoes in a row agree on: the
                    # clearance layer heeds it
                    self.nu_last = nu
            else:
                self.run_n = 0
                if in_outage:
                    self._reseed(zpt)
                elif not reinit:
                    if abs(nu) > glat and not (nu * self.nu_last > 0.0
                                               and abs(self.nu_last) > glat):
                        # beyond the statistical gate, within gate_m, and the echo before
                        # not as far off on the same side: taken as a sample gate_sigmas
                        # std off (its variance inflated, Huber's rule)
                        sw = nu / self.gate_sigmas
                        s = sw * sw
                    self._kf_update(ph, pd, nu, s)
                    self.nu_last = nu
                self._accept(zpt)
                if abs(a) <= self.r_half and abs(rng * cphi - self.h_d) <= self.e_max:
                    self.captured = 1  # an echo from below the vehicle, within e_max of h_d
        else:
            flags |= self._no_sample(fresh)
        flags |= self._outage()
        if not reinit and not (self._bounded(self.eta2) and self._bounded(self.P)
                               and self._bounded(self.p_xs)
                               and self._bounded([self.p_ss, self.spd])
                               and (self.corr_left == 0
                                    or self._bounded(self.corr))):
            reinit = True
        return self._back(flags, reinit, True, pitch)
