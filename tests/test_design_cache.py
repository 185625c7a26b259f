"""The design cache (:mod:`bottomfollow.designer.cache`): a design is byte-identical with
and without it (the C files, and design.json but for its stage timings ``timing_s``), a
warm cache is read (the cached computations are not run again), and a damaged or
unwritable cache is a miss, never an error."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bottomfollow.designer import cache
from bottomfollow.designer.cli.main import design_files
from bottomfollow.designer.config import default_config
from bottomfollow.designer.design import clearance, stability


def _design(monkeypatch: pytest.MonkeyPatch, root: Path | None) -> dict[str, str]:
    """The files of the default design, with the cache in ``root`` (``None``: off); the
    in-process memo of the clearance tables is emptied first, so the disk is asked."""
    if root is None:
        monkeypatch.setenv("BOTTOMFOLLOW_DESIGN_CACHE", "0")
    else:
        monkeypatch.delenv("BOTTOMFOLLOW_DESIGN_CACHE", raising=False)
        monkeypatch.setenv("BOTTOMFOLLOW_CACHE", str(root))
    clearance._tables.cache_clear()
    files, _ = design_files(default_config(), None)
    # the stages' wall times are the one part of design.json that differs run to run
    doc = json.loads(files["design.json"])
    assert set(doc.pop("timing_s")) >= {"stability", "clearance", "total"}
    files["design.json"] = json.dumps(doc)
    return files


def _cached(root: Path) -> dict[str, list[Path]]:
    return {kind: sorted((root / "design" / kind).rglob("*")) for kind in
            ("clearance", "stability", "templates")}


@pytest.fixture(scope="module")
def off() -> dict[str, str]:
    """The files of the default design computed with the cache off."""
    with pytest.MonkeyPatch.context() as mp:
        return _design(mp, None)


def test_byte_identical_with_and_without_the_cache(off: dict[str, str],
                                                     monkeypatch: pytest.MonkeyPatch,
                                                     tmp_path: Path) -> None:
    assert sorted(off) == ["CMakeLists.txt", "bf_controller.c", "bf_controller.h",
                           "design.json"]
    cold = _design(monkeypatch, tmp_path)
    stored = _cached(tmp_path)
    assert all(stored.values()), stored  # every kind written
    assert cold == off
    # warm: the cached computations must not run again
    with monkeypatch.context() as mp:
        def boom(*_: object, **__: object) -> None:
            raise AssertionError("recomputed although cached")

        mp.setattr(clearance, "pullup_loss", boom)
        mp.setattr(stability, "expm_norm_integral", boom)
        mp.setattr(stability, "critical_bandwidth", boom)
        assert _design(mp, tmp_path) == off
    # damaged (truncated) files are misses, computed and written again, whole
    for files in _cached(tmp_path).values():
        for f in files:
            if f.is_file():
                f.write_bytes(f.read_bytes()[:7])
    assert _design(monkeypatch, tmp_path) == off
    for kind in ("clearance", "stability"):
        for f in _cached(tmp_path)[kind]:
            with np.load(f, allow_pickle=False) as z:
                assert z.files


def test_unwritable_cache_is_no_error(off: dict[str, str], monkeypatch: pytest.MonkeyPatch,
                                      tmp_path: Path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    assert _design(monkeypatch, blocker) == off
    assert blocker.read_text() == "not a folder\n"


def test_digest_tells_inputs_apart() -> None:
    a = np.arange(6.0)
    assert cache.digest(a) == cache.digest(a.copy())
    assert cache.digest(a) != cache.digest(a.reshape(2, 3))  # same bytes, other shape
    assert cache.digest(a) != cache.digest(a.astype(np.float32))
    assert cache.digest(1.0, 2.0) != cache.digest(1.0, 2.0000000000000004)
    assert cache.digest(b"ab", b"c") != cache.digest(b"a", b"bc")


def test_a_result_of_another_layout_is_a_miss(monkeypatch: pytest.MonkeyPatch,
                                              tmp_path: Path) -> None:
    monkeypatch.setenv("BOTTOMFOLLOW_CACHE", str(tmp_path))
    monkeypatch.delenv("BOTTOMFOLLOW_DESIGN_CACHE", raising=False)
    calls = []

    def compute() -> dict[str, object]:
        calls.append(1)
        return {"x": np.array([1.0, 2.0]), "y": 3.0}

    first = cache.arrays("t", "k", ("x", "y"), compute)
    again = cache.arrays("t", "k", ("x", "y"), compute)
    assert len(calls) == 1
    assert np.array_equal(first["x"], again["x"]) and float(again["y"]) == 3.0
    # the same file asked for other names is a miss, recomputed
    other = cache.arrays("t", "k", ("x",), lambda: {"x": np.array([5.0])})
    assert other["x"].tolist() == [5.0]
    with pytest.raises(ValueError, match="declared"):
        cache.arrays("t", "k2", ("x",), lambda: {"z": 1.0})
