"""Controller and observer gains (Section 3, Step 2; Algorithm 1, step 2).

Signs follow the paper (design notes, Conventions): ``q_r = ... + K (eta1 - pi)``
with ``A_K = A_p + B_p K`` Hurwitz, and observers with ``- L (y - C eta)`` so
that ``A_L = A + L C`` (eq. 12) is Hurwitz. ``control.lqr`` returns ``G`` for
``u = -G x``; the paper's gains are its negatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Config, ConfigError, GainMode
from ..model import Model


@dataclass(frozen=True)
class GainSet:
    """Gains and the closed-loop matrices they give.

    Attributes
    ----------
    K : ndarray, shape (3,)
        State-feedback gain of eq. (11c) (rad/s per unit state).
    L1 : ndarray, shape (3, 2)
        Vehicle observer gain, eq. (11a); acts on ``[z - eta_z, z_s - F eta2]``.
    L2 : ndarray, shape (2N+1, 2)
        Seabed observer gain, eq. (11b).
    A_K, A_L : ndarray
        ``A_p + B_p K`` and eq. (12).
    source : str
        ``"given"`` or ``"lqr"``, with ``" (L2 by pole placement)"`` appended
        when ``gains.L2_poles`` is set.
    """

    K: np.ndarray
    L1: np.ndarray
    L2: np.ndarray
    A_K: np.ndarray
    A_L: np.ndarray
    source: str

    def eig_A_K(self) -> np.ndarray:
        """Eigenvalues of ``A_K``, sorted by real part."""
        return _sorted_eig(self.A_K)

    def eig_A_L(self) -> np.ndarray:
        """Eigenvalues of ``A_L``, sorted by real part."""
        return _sorted_eig(self.A_L)


def _sorted_eig(A: np.ndarray) -> np.ndarray:
    e = np.linalg.eigvals(A)
    return e[np.lexsort((e.imag, e.real))]


def observer_matrices(model: Model, L1: np.ndarray, L2: np.ndarray) -> np.ndarray:
    """``A_L`` of eq. (12): ``blkdiag(A_p, S) + [L1; L2] [C_m, F_m]``."""
    n = model.n_xi
    A = np.block([[model.A_p, np.zeros((3, n))], [np.zeros((n, 3)), model.S]])
    C = np.hstack([model.C_m, model.F_m])
    return A + np.vstack([L1, L2]) @ C


def lqr_gains(cfg: Config, model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """LQR gains: ``K`` for ``(A_p, B_p)``, ``L1``, ``L2`` by duality.

    The measurement splits into depth (sees only ``x_p``) and seabed (sees
    only ``xi``), so with diagonal weights the observer Riccati equation
    decouples and ``L1``, ``L2`` have the block structure of eq. (11).
    """
    import control  # 3 s to import (scipy.signal, matplotlib): only for LQR gains

    g = cfg.gains
    G, _, _ = control.lqr(model.A_p, model.B_p, np.diag(g.Q_K), np.array([[g.R_K]]))
    K = -np.asarray(G).ravel()
    c_z = model.C_m[:1, :]
    Go1, _, _ = control.lqr(model.A_p.T, c_z.T, np.diag(g.Q_L1), np.array([[g.R_L1]]))
    n = model.n_xi
    Go2, _, _ = control.lqr(model.S.T, model.F.reshape(n, 1), g.Q_L2 * np.eye(n),
                            np.array([[g.R_L2]]))
    L1 = np.zeros((3, 2))
    L1[:, 0] = -np.asarray(Go1).ravel()
    L2 = np.zeros((n, 2))
    L2[:, 1] = -np.asarray(Go2).ravel()
    return K, L1, L2


#: Largest relative error of the placed seabed observer poles accepted.
PLACEMENT_RTOL = 1e-2


def placed_L2(model: Model, poles: tuple[float, ...]) -> np.ndarray:
    """Seabed observer gain with ``eig(S + L2 F) = poles`` (Ackermann by duality).

    Parameters
    ----------
    model : Model
        Gives the exo-system ``S`` and its output ``F`` (``z_s = F xi``).
    poles : tuple of float
        ``2N + 1`` distinct negative reals (1/s).

    Returns
    -------
    ndarray, shape (2N+1, 2)
        ``L2`` with the block structure of eq. (11b): the first column (depth
        innovation) zero, the second the placed gain.

    Raises
    ------
    ConfigError
        ``gains.L2_poles`` if the placement fails (``(S, F)`` not observable) or
        the poles achieved are off by more than :data:`PLACEMENT_RTOL` relative
        (the gain grows like ``(pole / Omega_1)^(2N)``, so fast poles for
        ``N >= 2`` are ill-conditioned).
    """
    from scipy.signal import place_poles  # scipy.signal costs 1 s to import: only here

    n = model.n_xi
    try:
        res = place_poles(model.S.T, model.F.reshape(n, 1), np.asarray(poles, dtype=float))
    except ValueError as exc:
        raise ConfigError("gains.L2_poles", f"cannot place the seabed observer poles: {exc}"
                          ) from None
    L2 = np.zeros((n, 2))
    L2[:, 1] = -np.asarray(res.gain_matrix).ravel()
    # the gain grows like (pole / Omega_1)^(2N): check what was achieved
    got = np.sort(np.linalg.eigvals(model.S + np.outer(L2[:, 1], model.F)).real)
    want = np.sort(np.asarray(poles, dtype=float))
    err = float(np.max(np.abs(got - want) / np.abs(want)))
    if err > PLACEMENT_RTOL:
        raise ConfigError("gains.L2_poles", f"placement is ill-conditioned: the poles "
                          f"achieved are off by {err:.1e} relative (max "
                          f"{PLACEMENT_RTOL:g}); use slower poles or fewer harmonics")
    return L2


def design_gains(cfg: Config, model: Model) -> GainSet:
    """Gains from the configuration, checked for Hurwitz ``A_K`` and ``A_L``.

    Raises
    ------
    ConfigError
        If given gains leave ``A_K`` or ``A_L`` not Hurwitz (field
        ``gains.K`` or ``gains.L1``/``gains.L2``).

    ``gains.L2_poles``, when given, replaces ``L2`` in either mode
    (:func:`placed_L2`).
    """
    if cfg.gains.mode is GainMode.LQR:
        K, L1, L2 = lqr_gains(cfg, model)
    else:
        K = np.array(cfg.gains.K, dtype=float)
        L1 = np.array(cfg.gains.L1, dtype=float)
        L2 = np.array(cfg.gains.L2, dtype=float)
    if cfg.gains.L2_poles is not None:
        L2 = placed_L2(model, cfg.gains.L2_poles)
    A_K = model.A_p + model.B_p @ K.reshape(1, 3)
    A_L = observer_matrices(model, L1, L2)
    for name, M in (("gains.K", A_K), ("gains.L1/L2", A_L)):
        worst = float(np.max(np.linalg.eigvals(M).real))
        if worst >= 0.0:
            what = "A_p + B_p K" if name == "gains.K" else "A_L of eq. (12)"
            raise ConfigError(name, f"{what} is not Hurwitz (largest real part {worst:.4g})")
    source = cfg.gains.mode.value
    if cfg.gains.L2_poles is not None:
        source += " (L2 by pole placement)"
    return GainSet(K, L1, L2, A_K, A_L, source)
