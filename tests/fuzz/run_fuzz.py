"""Build and run the sanitizer fuzz driver against the generated controller.

``python -m tests.fuzz.run_fuzz [--steps N] [--seed S] [--out DIR]``.
The CI runs ``10**6`` steps per precision (a few seconds); the long mode is
``--steps 100000000`` (about 10 minutes per precision on one core). Exits
non-zero on the first bad output or sanitizer report.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

FLAGS = ["-std=c99", "-O1", "-g", "-fsanitize=address,undefined",
         "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-Wall", "-Wextra"]


def compiler() -> str | None:
    """A C compiler with sanitizer support (clang preferred)."""
    for cc in ("clang", "gcc", "cc"):
        if shutil.which(cc):
            return cc
    return None


def run(steps: int, seed: int, src_dir: Path, real: str,
        work: Path) -> subprocess.CompletedProcess[str]:
    """Compile ``fuzz_driver.c`` with the controller in ``src_dir`` and run it."""
    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler found")
    exe = work / f"fuzz_{real}"
    defs = ["-DBF_REAL_FLOAT"] if real == "float" else []
    subprocess.run([cc, *FLAGS, *defs, f"-I{src_dir}", str(HERE / "fuzz_driver.c"),
                    str(src_dir / "bf_controller.c"), "-lm", "-o", str(exe)], check=True,
                   capture_output=True, text=True)
    return subprocess.run([str(exe), str(steps), str(seed)], capture_output=True,
                          text=True, check=False,
                          env={"ASAN_OPTIONS": "detect_leaks=0", "UBSAN_OPTIONS":
                               "print_stacktrace=1:halt_on_error=1"})


def main(argv: list[str] | None = None) -> int:
    """Entry point: fuzz ``generated/`` (or ``--src``) in double and float."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=10**6)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--src", type=Path, default=ROOT / "generated")
    args = ap.parse_args(argv)
    status = 0
    with tempfile.TemporaryDirectory() as tmp:
        for real in ("double", "float"):
            r = run(args.steps, args.seed, args.src, real, Path(tmp))
            print(f"[{real}] {r.stdout.strip()} {r.stderr.strip()}".strip())
            status |= r.returncode
    return status


if __name__ == "__main__":
    sys.exit(main())
