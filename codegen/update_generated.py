"""Regenerate ``generated/`` from the default design: ``python -m codegen.update_generated``."""

from __future__ import annotations

import sys
from pathlib import Path

from codegen.render import render_controller
from designer.config import default_config
from designer.design import run_design

GENERATED = Path(__file__).resolve().parents[1] / "generated"


def write_generated(out: Path = GENERATED) -> list[str]:
    """Write the C of the default design into ``out``; returns the file names."""
    files = render_controller(run_design(default_config()))
    out.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (out / name).write_text(text, encoding="utf-8")
    return sorted(files)


def main() -> int:
    """Entry point."""
    for name in write_generated():
        print(f"wrote generated/{name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
