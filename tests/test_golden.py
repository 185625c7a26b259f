"""Golden test: ``generated/`` is the output of ``bottomfollow design`` (no CONFIG).

On a mismatch the test prints a unified diff. To update the committed files
after a deliberate change of the templates or the design, run::

    python -m codegen.update_generated

(or ``BF_UPDATE_GOLDEN=1 python -m pytest tests/test_golden.py``).
"""

from __future__ import annotations

import difflib
import os
from pathlib import Path

import pytest

from codegen.render import render_controller
from designer.config import default_config
from designer.design import run_design

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ROOT / "generated"


@pytest.fixture(scope="module")
def fresh() -> dict[str, str]:
    return render_controller(run_design(default_config()))


def test_generated_is_up_to_date(fresh: dict[str, str]) -> None:
    if os.environ.get("BF_UPDATE_GOLDEN"):
        from codegen.update_generated import write_generated

        write_generated()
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
        "generated/ is out of date; run `python -m codegen.update_generated`\n" + "\n".join(diffs)
    )


def test_two_designs_give_identical_files(fresh: dict[str, str]) -> None:
    again = render_controller(run_design(default_config()))
    assert again == fresh
