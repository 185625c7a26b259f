"""The README's commands run as written, after ``pip install .``, from an empty folder.

The commands are read from the README's text: every line starting with ``bottomfollow``
of the ``sh`` blocks under :data:`SECTIONS` (the dask block needs a cluster, the test
block is this suite). The fast test parses each one and resolves every name it uses
(shipped example, seabed, survey grid); the slow one installs the package into a folder
of its own and runs them all there, in order, with the console script (the subject of
the test, so by subprocess), and parses every JSON they print or write strictly.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from test_install import installed  # noqa: F401, F811  (the pip install --target fixture)

from bottomfollow.designer.cli import build_parser
from bottomfollow.designer.cli.tune import resolve_survey
from bottomfollow.designer.config import load_config
from bottomfollow.designer.seabed import resolve_seabed

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: Headings whose first ``sh`` block holds commands a user runs as written.
SECTIONS = ("## Install and run", "## Simulation",
            "### Design for your survey (`bottomfollow tune`)")


def readme_commands() -> list[list[str]]:
    """The ``bottomfollow`` command lines of :data:`SECTIONS`, in README order."""
    text = README.read_text(encoding="utf-8")
    out: list[list[str]] = []
    for heading in SECTIONS:
        at = text.index("\n" + heading + "\n")
        block = re.search(r"```sh\n(.*?)```", text[at:], re.S)
        assert block is not None, heading
        for line in block.group(1).splitlines():
            argv = shlex.split(line, comments=True)
            if argv and argv[0] == "bottomfollow":
                out.append(argv)
    return out


def _strict(text: str) -> Any:
    def bad(name: str) -> Any:
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=bad)


def test_readme_install_block_starts_with_pip_install() -> None:
    text = README.read_text(encoding="utf-8")
    at = text.index("\n## Install and run\n")
    block = re.search(r"```sh\n(.*?)```", text[at:], re.S)
    assert block is not None and block.group(1).startswith("pip install .")


def test_readme_commands_parse_and_name_shipped_things() -> None:
    cmds = readme_commands()
    assert len(cmds) >= 12 and ["bottomfollow", "--version"] in cmds
    made: set[str] = set()  # folders earlier commands write
    for argv in cmds:
        if argv[1:] == ["--version"]:
            continue
        args = build_parser().parse_args(argv[1:])
        config = getattr(args, "config", None)
        if config is not None and not any(config.startswith(m + "/") for m in made):
            load_config(config)  # a shipped example by name, from any folder
        if getattr(args, "seabed", None):
            resolve_seabed(args.seabed)
        if args.command == "tune":
            assert Path(resolve_survey(args.survey)).is_file()
        if getattr(args, "out", None):
            made.add(args.out)


@pytest.mark.slow
def test_readme_commands_run_as_written(installed: Path, tmp_path: Path) -> None:  # noqa: F811
    """Every README command exits 0 in an empty folder with the installed package (a
    command that appears twice runs once: the same folder, the same result)."""
    work = tmp_path / "empty"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "BOTTOMFOLLOW_BATHYMETRY"}
    env["PYTHONPATH"] = str(installed)
    script = installed / "bin" / "bottomfollow"
    seen: set[tuple[str, ...]] = set()
    for argv in readme_commands():
        if tuple(argv) in seen:
            continue
        seen.add(tuple(argv))
        exe = [str(script)] if script.is_file() else [sys.executable, "-m", "bottomfollow"]
        r = subprocess.run(exe + argv[1:], cwd=work, env=env, capture_output=True, text=True,
                           timeout=1800)
        assert r.returncode == 0, (argv, r.stderr[-2000:])
        if "--json" in argv:
            doc = _strict(r.stdout)
            if "converged" in doc:
                assert doc["converged"], argv
            if "converged_fraction" in doc:
                assert doc["converged_fraction"] == 1.0, argv
    for rel in ("build/paper/tables.json", "build/tune/tune.json", "build/design/design.json"):
        _strict((work / rel).read_text())
    # the tuned design's C beside the tune's results, nothing of the tune lost
    for name in ("config.toml", "tune.json", "report.md", "design.json", "bf_controller.c"):
        assert (work / "build" / "tune" / name).is_file(), name
