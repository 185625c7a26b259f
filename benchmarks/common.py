"""Shared pieces of the benchmarks: result rows, the machine, tools, subprocesses."""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

#: Output directory (git-ignored; nothing else is kept there).
RESULTS_DIR = Path(__file__).resolve().parent / "results"

PASS = "pass"
FAIL = "FAIL"
SKIP = "skipped"
#: A benchmark (or one part of it) raised: no figure, and ``--strict`` fails.
CRASH = "CRASHED"
#: A wall-clock target missed: a figure of the machine and its load, not of the code.
SLOW = "SLOW"


@dataclass
class Row:
    """One line of the results table.

    Attributes
    ----------
    area : str
        Benchmark group (``design``, ``grid``, ``C step``, ``simulation``).
    metric : str
        What was measured, with the conditions that matter.
    value : str
        The measured figure with its unit (or why there is none).
    target : str
        The acceptance target, empty for an informative figure.
    status : str
        ``pass``, ``FAIL``, ``skipped`` (a tool is missing, or a part is left out on
        purpose), ``CRASHED`` (the benchmark raised), ``SLOW`` (a wall-clock target
        missed, :func:`timing_verdict`) or empty (no target).
    """

    area: str
    metric: str
    value: str
    target: str = ""
    status: str = ""


@dataclass
class Section:
    """What one benchmark produced: table rows, raw data, notes."""

    name: str
    rows: list[Row] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def add(self, metric: str, value: str, target: str = "", status: str = "") -> None:
        """Append a row of this section's area."""
        self.rows.append(Row(self.name, metric, value, target, status))

    def skip(self, metric: str, why: str, target: str = "") -> None:
        """Append a row for a part that could not run, saying why."""
        self.rows.append(Row(self.name, metric, why, target, SKIP))
        self.notes.append(f"{metric}: {why}")

    def crash(self, metric: str, exc: BaseException, target: str = "") -> None:
        """Append a row for a part that raised ``exc`` (the caller printed the traceback)."""
        self.rows.append(Row(self.name, metric, f"benchmark failed: {exc!r}", target, CRASH))
        self.notes.append(f"{metric}: crashed with {exc!r}")

    def to_json(self) -> dict[str, Any]:
        """Plain data for ``results.json``."""
        return {"rows": [asdict(r) for r in self.rows], "data": self.data, "notes": self.notes}


def verdict(ok: bool) -> str:
    """``pass`` or ``FAIL``."""
    return PASS if ok else FAIL


def timing_verdict(ok: bool) -> str:
    """``pass`` or ``SLOW``: the verdict of a wall-clock target.

    Wall time depends on the machine and its load (instruction counts, sizes and
    errors do not), so a missed one is ``SLOW``, which only ``--strict-timing`` fails.
    """
    return PASS if ok else SLOW


def cpu_model() -> str:
    """CPU model name from ``/proc/cpuinfo`` (or :func:`platform.processor`)."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def tool_version(cmd: Sequence[str]) -> str | None:
    """First line of ``cmd`` output (``--version``), or None if the tool is missing."""
    if shutil.which(cmd[0]) is None:
        return None
    try:
        proc = subprocess.run(list(cmd), capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    text = (proc.stdout or proc.stderr).strip()
    return text.splitlines()[0] if text else None


def load_average() -> float:
    """1-minute load average (other work on the machine), NaN if unknown."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def machine_info() -> dict[str, Any]:
    """Where the benchmarks ran: platform, CPU model, cores, tool versions."""
    import casadi
    import numpy

    try:
        load = list(os.getloadavg())
    except OSError:
        load = []
    return {
        "platform": platform.platform(),
        "cpu_model": cpu_model(),
        "cores": os.cpu_count(),
        "load_average_at_start": [round(v, 2) for v in load],
        "python": sys.version.split()[0],
        "numpy": numpy.__version__,
        "casadi": str(getattr(casadi, "__version__", "unknown")),
        "gcc": tool_version(["gcc", "--version"]),
        "clang": tool_version(["clang", "--version"]),
        "valgrind": tool_version(["valgrind", "--version"]),
    }


def machine_line(m: dict[str, Any]) -> str:
    """One-line summary of :func:`machine_info`."""
    return (f"{m['platform']}, {m['cpu_model']}, {m['cores']} cores, Python {m['python']}, "
            f"CasADi {m['casadi']}, gcc: {m['gcc'] or 'missing'}, clang: {m['clang'] or 'missing'}"
            f", valgrind: {m['valgrind'] or 'missing'}")


class CommandError(RuntimeError):
    """A benchmark subprocess failed."""


def run(cmd: Sequence[str | Path], cwd: Path | None = None, timeout: float = 600.0,
        env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """Run ``cmd`` (in ``env``, default this process's environment); raise
    :class:`CommandError` with its output if it fails."""
    args = [str(c) for c in cmd]
    try:
        proc = subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                              check=False, env=env)
    except subprocess.TimeoutExpired as exc:
        raise CommandError(f"timed out after {timeout:g} s: {' '.join(args)}") from exc
    if proc.returncode != 0:
        raise CommandError(f"exit {proc.returncode}: {' '.join(args)}\n"
                           f"{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
    return proc


def markdown_table(rows: Sequence[Row]) -> str:
    """The rows as one markdown table (area, metric, value, target, status)."""
    head = ["area", "metric", "value", "target", "status"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r.area, r.metric, r.value, r.target, r.status]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def fmt_s(seconds: float) -> str:
    """Seconds with a sensible number of digits."""
    return f"{seconds:.3f} s" if seconds < 10 else f"{seconds:.1f} s"
