"""The ``bottomfollow`` command line (``docs/interfaces.md``).

Exit codes: 0 success, 2 bad usage or invalid input (one line naming the
field, no traceback), 1 a failed computation. Output folders are written to
a temporary sibling and renamed into place, so a failure leaves nothing
half-written.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import Any

from bottomfollow import __version__

from ..config import CollocationMethod, Config, ConfigError, load_config, shipped_examples
from ..outdir import OutputDirError
from .outputs import check_out, input_files, write_out
from .progress import progress_lines

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2

#: The files ``design`` writes (besides the manifest).
DESIGN_FILES = ("design.json", "bf_controller.h", "bf_controller.c", "CMakeLists.txt")


class UsageError(Exception):
    """Bad command-line usage (exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # argparse would exit 2 with usage text
        raise UsageError(f"{self.prog}: {message}")


def design_files(cfg: Config, progress: Callable[[str], None] | None) -> tuple[dict[str, str], Any]:
    """Run the design and render every output file (nothing written yet)."""
    from ..controller.emit import render_controller
    from ..design import run_design

    if cfg.method is CollocationMethod.PAPER:
        raise ConfigError(
            "collocation.method",
            "'paper' (eq. 15 basis) is for comparison in the Python API; "
            "code generation needs 'orbit' or 'chebyshev'",
        )
    from .. import strictjson

    design = run_design(cfg, progress)
    files = dict(render_controller(design))
    files["design.json"] = strictjson.dumps(design.to_json(), indent=2, sort_keys=False) + "\n"
    return files, design


def _stable(x: float) -> str:
    return "stable" if x < 0.0 else "NOT stable"


def cmd_design(args: argparse.Namespace) -> int:
    """``bottomfollow design [CONFIG] [--out DIR]``."""
    cfg = load_config(args.config)
    inputs = input_files(args.config)
    check_out(args, "design", DESIGN_FILES, inputs)
    say = progress_lines(args.verbose)
    files, design = design_files(cfg, say)
    if not args.allow_unstable:
        design.require_stable()  # exit 1, nothing written
    out = write_out(args, files, "design", inputs)
    j = design.to_json()
    reg, st = j["regulator"], j["stability"]
    v = st["verdict"]
    ap = cfg.autopilot
    margin = "n/a" if v["margin"] is None else f"{v['margin']:.3g}x"
    print(f"bottomfollow design '{cfg.name}': N = {cfg.exo.N}, T_x = {cfg.exo.T_x:g} m, "
          f"gains {j['gains']['source']}")
    print(f"  stability: {'stable' if v['stable'] else 'NOT STABLE (--allow-unstable)'}; "
          f"autopilot bandwidth lambda_u = {ap.lambda_u:g}, lambda_q = {ap.lambda_q:g} 1/s, "
          f"critical {st['lambda_critical']:.4g} 1/s, margin {margin}"
          + "".join(f"; {r}" for r in v["reasons"]))
    print(f"  K = {[round(k, 4) for k in j['gains']['K']]}")
    print(f"  max Re eig(A_K) = {max(e[0] for e in j['eig_A_K']):.4g}, "
          f"max Re eig(A_L) = {max(e[0] for e in j['eig_A_L']):.4g}")
    print(f"  regulator: {reg['method']}, {reg['n_points']} points, residual at collocation "
          f"{reg['residual_collocation']:.2e}, off-grid {reg['residual_test']:.2e} "
          f"({reg['solver']})")
    print(f"  small-gain lambda* {st['lambda_star_integral']:.4g} (integral), "
          f"{st['lambda_star_bound']:.4g} (bound) 1/s")
    el = st["echo_loop"]
    ar = el["altitude_as_range"]
    print(f"  echo-sounder loop ({cfg.sensor.preset}), linearised over the envelope: "
          f"bf_step_range with AHRS {_stable(el['range_ahrs']['max_re'])} (max Re "
          f"{el['range_ahrs']['max_re']:.3g} 1/s), without AHRS "
          f"{_stable(el['range_no_ahrs']['max_re'])} (max Re "
          f"{el['range_no_ahrs']['max_re']:.3g} 1/s); the raw range taken as altitude "
          f"(bf_step) {_stable(ar['max_re'])} (max Re {ar['max_re']:.3g} 1/s at pitch "
          f"{ar['at_pitch_deg']:.0f} deg, slope {ar['at_slope']:.2f})")
    print(f"  total {j['timing_s']['total']:.2f} s; wrote {out}/ "
          f"({', '.join(sorted(files))})")
    return EXIT_OK


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with every subcommand; with ``command="design"``, the one
    that :func:`main` parses ``bottomfollow design ...`` with: ``design`` alone (the
    other subcommands' modules import the simulator and tune, 0.3 s that ``design``
    does not use; the messages are the same, since :class:`_Parser` prints no usage)."""
    p = _Parser(prog="bottomfollow", description="Design, simulate and generate the "
                "bottom-following output regulator of a small AUV.")
    p.add_argument("--version", action="version", version=f"bottomfollow {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    d = sub.add_parser("design", help="full design: regulator table, gains, stability, C code",
                       description="Full design. With no CONFIG, the paper's configuration "
                       "(Tables 1 and 2, N = 1, T_x = 100 m).")
    d.add_argument("config", nargs="?", default=None, help="configuration TOML file, or the "
                   "name of a shipped example: " + ", ".join(shipped_examples())
                   + " (default: the paper's)")
    d.add_argument("--out", default="build/design", help="output folder (default build/design)")
    d.add_argument("--force", action="store_true", help="write into a folder that holds files "
                   "bottomfollow did not write (same-named files are overwritten)")
    d.add_argument("--allow-unstable", action="store_true", help="write a design that its "
                   "own analysis shows unstable (otherwise refused, exit 1)")
    d.add_argument("-v", "--verbose", action="store_true", help="every progress message on "
                   "stderr (default: on a terminal; otherwise one line per stage)")
    d.set_defaults(func=cmd_design)
    if command == "design":
        return p
    # the subcommands' modules import numpy, CasADi and the simulator: only here, so
    # that ``bottomfollow --version`` (answered by :func:`main` before) stays quick
    from . import bound as bound_cmd
    from . import paper as paper_cmd
    from . import sim as sim_cmd
    from . import tune as tune_cmd

    for mod in (sim_cmd, paper_cmd, tune_cmd, bound_cmd):
        mod.register(sub)
    return p


def _failure(exc: Exception) -> tuple[int, str] | None:
    """The exit code and message of an error that :func:`main` reports (``None``: not
    one of those, it propagates). The error classes are imported here, on the error
    path, so that ``design`` does not import the modules of tune and the seabeds."""
    from ..design.stability import UnstableDesignError
    from ..regulator import RegulatorError
    from ..seabed import SeabedError
    from ..tune import TuneError

    if isinstance(exc, UsageError | ConfigError | SeabedError | OutputDirError):
        return EXIT_USAGE, f"error: {exc}"
    if isinstance(exc, RegulatorError | UnstableDesignError | TuneError):
        return EXIT_FAILED, f"error: {exc}"
    if isinstance(exc, RuntimeError | ArithmeticError | OSError):
        return EXIT_FAILED, f"error: computation failed: {exc}"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    words = list(sys.argv[1:] if argv is None else argv)
    if words == ["--version"]:
        # what the parser's --version prints, without importing the subcommands
        print(f"bottomfollow {__version__}")
        return EXIT_OK
    try:
        args = build_parser("design" if words[:1] == ["design"] else None).parse_args(words)
        return int(args.func(args))
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return EXIT_FAILED
    except Exception as exc:
        failure = _failure(exc)
        if failure is None:
            raise
        print(failure[1], file=sys.stderr)
        return failure[0]


if __name__ == "__main__":
    sys.exit(main())
