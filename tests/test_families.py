"""The synthetic seabed families (``--seabed family:NAME:...``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bottomfollow.designer.seabed import SeabedError, resolve_seabed
from bottomfollow.designer.seabed.families import FAMILIES, draw_family, family_seabed


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_every_family_draws_and_replays_from_its_name(name: str) -> None:
    rng = np.random.default_rng(7)
    for _ in range(3):
        spec = draw_family(name, rng)
        sb = resolve_seabed(spec)
        again = resolve_seabed(sb.name)  # the canonical name replays the same profile
        assert sb.name == again.name == spec
        np.testing.assert_array_equal(sb.depth, again.depth)
        assert sb.length == pytest.approx(600.0)
        assert np.all(np.isfinite(sb.depth)) and float(sb.depth.min()) > 0.0


def test_sandwaves_are_the_stated_sine() -> None:
    sb = family_seabed("family:sandwaves:wavelength=10,amplitude=1.5,length=200,spacing=0.5")
    assert float(sb.depth.max() - sb.depth.min()) == pytest.approx(3.0, abs=0.05)
    # one period of 10 m: the profile repeats
    np.testing.assert_allclose(sb.depth[20:], sb.depth[:-20], atol=1e-9)


def test_ramps_rise_at_the_stated_slope() -> None:
    sb = family_seabed("family:ramps:slope_deg=20,height=10,lead=30,plateau=50")
    x = np.array([35.0, 45.0])
    dz = float(np.diff(sb.depth_at(x))[0])
    assert -dz / 10.0 == pytest.approx(math.tan(math.radians(20.0)), rel=1e-6)
    assert float(sb.depth.min()) == pytest.approx(38.0)
    assert float(sb.depth[0]) == pytest.approx(48.0)


def test_steps_and_shelf_reach_their_heights() -> None:
    steps = family_seabed("family:steps:height=4")
    assert float(steps.depth.max() - steps.depth.min()) == pytest.approx(4.0)
    shelf = family_seabed("family:shelf:drop=6,drop_deg=35")
    assert float(shelf.depth[0]) == pytest.approx(48.0)  # starts on the shelf
    assert float(shelf.depth.max()) == pytest.approx(54.0)


@pytest.mark.parametrize("spec, words", [
    ("family:", "unknown family"),
    ("family:dunes", "unknown family"),
    ("family:sandwaves:wave=3", "KEY=VALUE"),
    ("family:sandwaves:wavelength=x", "not a number"),
    ("family:sandwaves:wavelength=0.1", "outside"),
    ("family:ramps:height=100,depth=48", "above the surface"),
    ("family:flat:length=10,spacing=8", "half the length"),
    ("family:flat:a:b", "expected family:NAME"),
])
def test_bad_family_specifications_name_the_problem(spec: str, words: str) -> None:
    with pytest.raises(SeabedError, match=words):
        resolve_seabed(spec)
