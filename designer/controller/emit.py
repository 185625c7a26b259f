"""Render and write the C files of a design (the glue between design and templates)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

from ...codegen.render import render_params
from .. import cache
from .params import controller_params


def render_controller(design: Any) -> dict[str, str]:
    """Render ``bf_controller.h``, ``bf_controller.c`` and ``CMakeLists.txt``.

    Parameters
    ----------
    design : designer.design.Design

    Returns
    -------
    dict
        File name -> file text (byte-identical across runs for one design; the compiled
        templates are kept in the design cache, :func:`..cache.template_folder`).
    """
    return render_params(controller_params(design), cache.template_folder())


def write_controller(design: Any, out_dir: str | Path) -> list[Path]:
    """Render and write the C files into ``out_dir`` (created if needed).

    Each file is written to a temporary file in ``out_dir`` and renamed into
    place, so a file is never left half-written.

    Returns
    -------
    list of Path
        The written files, in :data:`OUTPUTS` order.
    """
    files = render_controller(design)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in files.items():
        target = out / name
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=out)
        try:
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
                fh.write(text)
            os.chmod(tmp, 0o644)
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        paths.append(target)
    return paths
