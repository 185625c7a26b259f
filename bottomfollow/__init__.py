"""bottomfollow: design the bottom-following controller of a small AUV and emit it as C.

The package holds:

* :mod:`bottomfollow.designer` -- the design toolchain (configuration, model,
  regulator equations, gains and stability, controller parameters and the
  Python reference of the C, seabeds, the simulator, the reports, the CLI);
* :mod:`bottomfollow.codegen` -- the C code generator (jinja2 templates, the
  CasADi expression printer);
* :mod:`bottomfollow.examples` -- the shipped example configurations.

The console script is ``bottomfollow`` (:func:`bottomfollow.designer.cli.main`).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("bottomfollow")
except PackageNotFoundError:  # pragma: no cover - only when run from an uninstalled tree
    __version__ = "0+unknown"
