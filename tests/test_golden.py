"""Golden test: ``generated/`` is the output of ``bottomfollow design`` (no CONFIG).

On a mismatch the test prints a unified diff. To update the committed files
after a deliberate change of the templates or the design, run::

    BF_UPDATE_GOLDEN=1 python -m pytest tests/test_golden.py
"""

from __future__ import annotations

import difflib
import os
from pathlib import Path

import pytest

from bottomfollow.designer.config import default_config
from bottomfollow.designer.controller.emit import render_controller
from bottomfollow.designer.design import Design, run_design

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ROOT / "generated"


@pytest.fixture(scope="module")
def fresh(default_design: Design) -> dict[str, str]:
    """The session's default design (tests/conftest.py) rendered."""
    return render_controller(default_design)


def test_generated_is_up_to_date(fresh: dict[str, str]) -> None:
    if os.environ.get("BF_UPDATE_GOLDEN"):
        for name, text in fresh.items():
            (GENERATED / name).write_text(text, encoding="utf-8")
    diffs = []
    for name, text in sorted(fresh.items()):
        path = GENERATED / name
        old = path.read_text() if path.exists() else ""
        if old != text:
            diffs.append("".join(difflib.unified_diff(
                old.splitlines(keepends=True), text.splitlines(keepends=True),
                fromfile=f"generated/{name} (committed)", tofile=f"generated/{name} (fresh)",
                n=2))[:20000])
    assert not diffs, (
        "generated/ is out of date; run `BF_UPDATE_GOLDEN=1 python -m pytest "
        "tests/test_golden.py`\n" + "\n".join(diffs)
    )


def test_two_designs_give_identical_files(fresh: dict[str, str]) -> None:
    """A second, independent design gives the same files."""
    again = render_controller(run_design(default_config()))
    assert again == fresh
