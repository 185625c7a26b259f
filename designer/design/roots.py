"""Bisection, the one root finder of the design's scalar crossings (the critical
autopilot bandwidth, :mod:`.stability`; the chi-square quantile of the capture
governor, :func:`..controller.params.chi2_even_quantile`): no scipy.optimize on
the design command's path."""

from __future__ import annotations

from collections.abc import Callable


def bisect(true_at: Callable[[float], bool], x_true: float, x_false: float, *,
           atol: float = 0.0, rtol: float = 0.0, max_iter: int = 200) -> float:
    """The point where ``true_at`` changes between ``x_true`` (where it holds) and
    ``x_false`` (where it does not), by bisection.

    Halves the bracket until its width is at most ``atol + rtol |midpoint|``, or its
    ends are adjacent doubles, or after ``max_iter`` halvings; returns the midpoint
    of the last bracket.
    """
    a, b = float(x_true), float(x_false)
    for _ in range(max_iter):
        if not abs(b - a) > atol + rtol * abs(0.5 * (a + b)):
            break
        m = 0.5 * (a + b)
        if m in (a, b):  # the bracket is two adjacent doubles
            break
        if true_at(m):
            a = m
        else:
            b = m
    return 0.5 * (a + b)


__all__ = ["bisect"]
