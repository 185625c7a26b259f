"""A cache on disk for the design's pure computations (issue 22: ``bottomfollow design``
under 1.5 s).

A computation whose result is a function of its inputs alone (the clearance
layer's pull-up table, the stability stage's integral and critical bandwidth,
the compiled templates) is stored under ``$BOTTOMFOLLOW_CACHE/design`` (else the
user cache folder of ``platformdirs``, ``~/.cache/bottomfollow/design`` on
Linux), named by the SHA-256 of everything it depends on: the inputs' bytes,
the source text of the module that computes it, and the numpy version. A
cached result is the computed one bit for bit (arrays stored in ``.npy``
form, read back without pickle), so a design is byte-identical with and
without the cache (``tests/test_design_cache.py``).

The cache is an optimisation only: an unwritable folder, a missing, truncated
or foreign file is a miss (the result is computed and, when possible, stored);
files are written under a temporary name and renamed into place, so
concurrent processes (the test workers, a tune) share it safely.
``BOTTOMFOLLOW_DESIGN_CACHE=0`` turns it off.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: Bumped when the file layout changes (old files are then ignored).
LAYOUT = 1


def enabled() -> bool:
    """False when ``BOTTOMFOLLOW_DESIGN_CACHE`` is ``0`` (or ``off``, ``false``, ``no``)."""
    flag = os.environ.get("BOTTOMFOLLOW_DESIGN_CACHE", "1").strip().lower()
    return flag not in {"0", "off", "false", "no"}


def folder(kind: str) -> Path:
    """The cache folder of one kind of result (not created here)."""
    env = os.environ.get("BOTTOMFOLLOW_CACHE")
    if env:
        root = Path(env)
    else:
        import platformdirs  # only when the cache is looked for

        root = Path(platformdirs.user_cache_dir("bottomfollow"))
    return root / "design" / kind


def source_text(module_file: str) -> bytes:
    """The bytes of a module's source file (a cache key part: editing it invalidates)."""
    return Path(module_file).read_bytes()


def digest(*parts: Any) -> str:
    """SHA-256 (hex) of the parts: bytes as they are, numpy arrays by dtype, shape and
    bytes, anything else by ``repr`` (floats' ``repr`` is exact)."""
    import numpy as np

    h = hashlib.sha256(f"layout {LAYOUT} numpy {np.__version__}".encode())
    for p in parts:
        if isinstance(p, bytes):
            b = p
        elif isinstance(p, np.ndarray):
            a = np.ascontiguousarray(p)
            b = f"{a.dtype.str}{a.shape}".encode() + a.tobytes()
        else:
            b = repr(p).encode()
        h.update(len(b).to_bytes(8, "little"))
        h.update(b)
    return h.hexdigest()


def _load(path: Path, names: tuple[str, ...]) -> dict[str, Any] | None:
    import numpy as np

    try:
        with np.load(path, allow_pickle=False) as z:
            if sorted(z.files) != sorted(names):
                return None
            return {n: z[n] for n in names}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
        return None


def _store(path: Path, arrays: dict[str, Any]) -> None:
    import numpy as np

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name, suffix=".tmp", dir=path.parent)
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    except OSError:
        try:
            os.remove(tmp)
        except OSError:
            pass


def arrays(kind: str, key: str, names: tuple[str, ...],
           compute: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """The arrays ``names`` of one computation: read from the cache file ``key`` of
    ``kind``, else ``compute()`` (a dict of those names to arrays or numbers), stored.

    The values come back as numpy arrays (a number as a 0-d array).
    """
    import numpy as np

    if not enabled():
        return {n: np.asarray(v) for n, v in compute().items()}
    path = folder(kind) / f"{key}.npz"
    hit = _load(path, names)
    if hit is not None:
        return hit
    out = {n: np.asarray(v) for n, v in compute().items()}
    if sorted(out) != sorted(names):
        raise ValueError(f"cache {kind}: computed {sorted(out)}, declared {sorted(names)}")
    _store(path, out)
    return out


def template_folder() -> Path | None:
    """The folder for the compiled templates (:func:`bottomfollow.codegen.render.render_params`
    keeps jinja's bytecode cache under it), created; ``None`` when the cache is off or
    cannot be written."""
    if not enabled():
        return None
    p = folder("templates")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return p if os.access(p, os.W_OK) else None
