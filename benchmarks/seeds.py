"""The seed protocol: seeds that tune, and seeds that report (issue 20, item 4).

A default of the controller or of a baseline may be chosen by looking at runs
drawn with :data:`TUNING_SEEDS` only. Figures in the README, and the
acceptance counts of the issues, come from :data:`REPORT_SEEDS`, which no
tuning has looked at. A test never pins a count measured on either.

``TUNING_SEEDS`` are the random-cut draws the slope tracker's gains were
chosen on (stop 17: 5, 11, 23, 37); 41 and 53 were looked at as held-out
draws then, so they are neither tuning nor report seeds from now on.

:data:`INPUT_SEEDS` are neither: they draw the synthetic inputs of the cost,
agreement and speed benchmarks (``c_step``'s measurement and stress sequences,
``simulation``'s timed Monte Carlo), whose figures are instruction counts, wall
times and bit-for-bit agreement, never a figure of merit of the controller.
"""

from __future__ import annotations

#: Draws a default may be tuned on (random cuts, synthetic families, noise).
TUNING_SEEDS: tuple[int, ...] = (5, 11, 23, 37)

#: Draws that figures are reported on; never used to choose anything.
REPORT_SEEDS: tuple[int, ...] = (1001, 1002, 1003, 1004, 1005)

#: Seen once as held-out draws (stop 17); used for nothing from now on.
RETIRED_SEEDS: tuple[int, ...] = (41, 53)

#: Inputs of the cost, agreement and speed benchmarks (no figure of merit is read off them).
INPUT_SEEDS: dict[str, int] = {"measurement_sequence": 2024, "stress_sequence": 7,
                               "timed_monte_carlo": 3}
