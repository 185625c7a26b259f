"""Chebyshev nodes, differentiation matrices and barycentric interpolation.

References: Trefethen, *Spectral Methods in MATLAB* (2000), ch. 6 (``cheb``);
Berrut & Trefethen, "Barycentric Lagrange interpolation", SIAM Review 46
(2004), eqs. (4.2) and (5.4) for the weights.
"""

from __future__ import annotations

import numpy as np


def lobatto(n: int, lo: float, hi: float) -> np.ndarray:
    """``n`` Chebyshev-Lobatto points on ``[lo, hi]``, increasing."""
    k = np.arange(n)
    x = -np.cos(np.pi * k / (n - 1))
    return lo + 0.5 * (hi - lo) * (x + 1.0)


def lobatto_weights(n: int) -> np.ndarray:
    """Barycentric weights of :func:`lobatto` (any affine map, increasing order)."""
    wts = (-1.0) ** np.arange(n)
    wts[0] *= 0.5
    wts[-1] *= 0.5
    return wts


def gauss(n: int, lo: float, hi: float) -> np.ndarray:
    """``n`` Chebyshev points of the first kind on ``[lo, hi]``, increasing."""
    k = np.arange(n)
    x = -np.cos((2 * k + 1) * np.pi / (2 * n))
    return lo + 0.5 * (hi - lo) * (x + 1.0)


def gauss_weights(n: int) -> np.ndarray:
    """Barycentric weights of :func:`gauss` (increasing order)."""
    k = np.arange(n)
    return (-1.0) ** k * np.sin((2 * k + 1) * np.pi / (2 * n))


def diff_matrix(x: np.ndarray, wts: np.ndarray) -> np.ndarray:
    """Differentiation matrix of the polynomial interpolant on nodes ``x``.

    ``D[i, j] = (w_j / w_i) / (x_i - x_j)`` off the diagonal and the negative
    row sum on it (Berrut & Trefethen 2004, eq. 9.4).
    """
    n = len(x)
    dx = x[:, None] - x[None, :]
    np.fill_diagonal(dx, 1.0)
    D = (wts[None, :] / wts[:, None]) / dx
    np.fill_diagonal(D, 0.0)
    D[np.arange(n), np.arange(n)] = -D.sum(axis=1)
    return D


def basis(x: np.ndarray, nodes: np.ndarray, wts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lagrange basis values and derivatives at points ``x`` (barycentric form).

    Parameters
    ----------
    x : ndarray, shape (m,)
        Evaluation points.
    nodes, wts : ndarray, shape (n,)
        Interpolation nodes and their barycentric weights.

    Returns
    -------
    ell, dell : ndarray, shape (m, n)
        ``ell[i, j] = l_j(x_i)`` and ``dell[i, j] = l_j'(x_i)``. At a point
        that coincides with a node, the exact cardinal values are returned and
        the derivative is the row of the differentiation matrix.
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    diff = x[:, None] - nodes[None, :]
    hit = np.abs(diff) < 1e-14 * max(1.0, float(np.max(np.abs(nodes))))
    safe = np.where(hit, 1.0, diff)
    g = wts[None, :] / safe
    G = g.sum(axis=1, keepdims=True)
    ell = g / G
    dg = -g / safe
    dG = dg.sum(axis=1, keepdims=True)
    dell = (dg * G - g * dG) / G**2
    rows = np.nonzero(hit.any(axis=1))[0]
    if rows.size:
        D = diff_matrix(nodes, wts)
        for i in rows:
            j = int(np.argmax(hit[i]))
            ell[i] = 0.0
            ell[i, j] = 1.0
            dell[i] = D[j]
    return ell, dell
