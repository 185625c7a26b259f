"""Write a ``--out`` folder: a new one through a renamed temporary sibling, an existing
one file by file under an interim manifest. See :mod:`bottomfollow.designer.outdir`.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import stat
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from .plan import (
    MANIFEST,
    _check_names,
    _encode,
    _inspect,
    _manifest_bytes,
    _Plan,
    _probe,
    _sha256_file,
    _umask,
)


def _write_fd(fd: int, data: bytes) -> None:
    """Write all of ``data`` to ``fd`` and flush it to disk."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]
    os.fsync(fd)


def _write_new_file(path: Path, data: bytes) -> None:
    """Create ``path`` (it must not exist) with mode ``0o666 & ~umask``."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags, 0o666)
    try:
        _write_fd(fd, data)
    finally:
        os.close(fd)


def _write_temp(path: Path, data: bytes, mode: int) -> Path:
    """Write ``data`` to a new temporary file beside ``path`` and return its path."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:64]}.tmp-", dir=path.parent)
    try:
        os.fchmod(fd, mode)
        _write_fd(fd, data)
    except BaseException:
        os.close(fd)
        os.unlink(tmp)
        raise
    os.close(fd)
    return Path(tmp)


def _fsync_dir(path: Path) -> None:
    """Flush a folder's entries to disk, where the platform allows it (best effort)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _rmdir_up(path: Path, stop: Path) -> None:
    """Remove ``path`` and its parents below ``stop`` while they are empty."""
    while path != stop and stop in path.parents:
        try:
            os.rmdir(path)
        except OSError:
            return
        path = path.parent


# --------------------------------------------------------------------------- writing


def write_output_dir(
    out: str | os.PathLike[str],
    files: Mapping[str, str | bytes],
    *,
    command: str,
    force: bool = False,
    inputs: Sequence[str | os.PathLike[str]] = (),
) -> list[Path]:
    """Write ``files`` and the manifest into the folder ``out``, following the module rules.

    Parameters
    ----------
    out : str or path-like
        The ``--out`` folder (``"."`` is the current folder). Missing parents are created.
    files : mapping of str to str or bytes
        Relative name (``"main.c"``, ``"figs/a.png"``) to content; ``str`` is written as
        UTF-8.
    command : str
        The command writing the folder (e.g. ``"design"``), recorded in the manifest for
        each of its files.
    force : bool, optional
        ``--force``: overwrite same-named files bottomfollow did not write, or that were
        changed since, or another command's results. Nothing but this command's own
        unchanged files is ever deleted.
    inputs : sequence of path-like, optional
        The command's input files: never overwritten or removed, even with ``force``.

    Returns
    -------
    list of Path
        The paths written (``out / name``, in the order of ``files``), the manifest last.

    Raises
    ------
    OutputDirError
        ``out`` must not be written (nothing has been written).
    ValueError
        A name is not a relative path inside ``out`` (a programming error).
    TypeError
        A name or a content has the wrong type.
    OSError
        Writing failed; temporary files are removed, and a folder being created is not
        left behind.
    """
    if not isinstance(command, str) or not command:
        raise TypeError("command must be a non-empty str")
    names = _check_names(files)
    data = {name: _encode(files[name], name) for name in names}
    digests = {name: hashlib.sha256(blob).hexdigest() for name, blob in data.items()}
    plan = _inspect(out, names, force, command, inputs)
    listed = {**{n: plan.ours[n] for n in plan.kept}, **digests}
    owner = {n: plan.owner[n] for n in plan.kept}
    manifest = _manifest_bytes(command, listed, owner, {})
    if plan.create:
        _create_dir(plan.root, data, manifest)
    else:
        _update_dir(plan, data, digests, command, manifest)
    base = Path(out)
    return [base / name for name in names] + [base / MANIFEST]


def _remove_made(made: list[Path], *, stop_at_first_failure: bool) -> None:
    """Remove the folders a failed write created (``made``, outermost first), deepest
    first and only while empty."""
    for folder in reversed(made):
        try:
            os.rmdir(folder)
        except OSError:
            if stop_at_first_failure:
                return


def _create_dir(root: Path, data: Mapping[str, bytes], manifest: bytes) -> None:
    """Write a new folder ``root``: fill a temporary sibling, then rename it into place."""
    missing: list[Path] = []
    parent = root.parent
    while not os.path.lexists(parent):
        missing.append(parent)
        parent = parent.parent
    made: list[Path] = []  # parents created here, outermost first
    tmp: Path | None = None
    try:
        for folder in reversed(missing):
            os.mkdir(folder)  # mode 0o777 & ~umask
            made.append(folder)
        tmp = Path(tempfile.mkdtemp(prefix=f".{root.name[:64]}.tmp-", dir=root.parent))
        for name, blob in data.items():
            path = tmp / name
            os.makedirs(path.parent, exist_ok=True)
            _write_new_file(path, blob)
        _write_new_file(tmp / MANIFEST, manifest)
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp made it 0o700
        _fsync_dir(tmp)
        os.rename(tmp, root)
        tmp = None
        _fsync_dir(root.parent)
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        _remove_made(made, stop_at_first_failure=True)
        raise


def _update_dir(
    plan: _Plan,
    data: Mapping[str, bytes],
    digests: Mapping[str, str],
    command: str,
    manifest: bytes,
) -> None:
    """Write into the existing folder ``plan.root``.

    Every file goes to a temporary name beside its target first. A manifest listing both
    the old digests and the new ones (``"pending"``) is put in place before the first file
    is replaced, so a run interrupted half-way still leaves a folder whose files all count
    as bottomfollow's own. Then each file is replaced, stale files are removed, and the
    final manifest is written last.
    """
    root = plan.root
    mode = 0o666 & ~_umask()
    made: list[Path] = []  # folders created here, outermost first
    temps: dict[str, Path] = {}
    old_manifest = _read_regular(root / MANIFEST)
    restorable = old_manifest is not None or not os.path.lexists(root / MANIFEST)
    interim_written = replaced_any = False
    try:
        for name in data:
            folder = root / name
            missing: list[Path] = []
            for ancestor in folder.parents:
                if ancestor == root or os.path.lexists(ancestor):
                    break
                missing.append(ancestor)
            for ancestor in reversed(missing):
                os.mkdir(ancestor)
                made.append(ancestor)
        for name, blob in data.items():
            temps[name] = _write_temp(root / name, blob, mode)
        interim = _manifest_bytes(command, plan.ours, plan.owner, digests)
        _replace_file(root / MANIFEST, interim, mode)
        interim_written = True
        for name in data:
            os.replace(temps[name], root / name)
            replaced_any = True
            del temps[name]
        for name in plan.stale:
            path = root / name
            if _probe(root, name) == "file" and _sha256_file(path) == plan.ours[name]:
                os.unlink(path)
                _rmdir_up(path.parent, root)
        _replace_file(root / MANIFEST, manifest, mode)
        _fsync_dir(root)
    except BaseException:
        for tmp in temps.values():
            try:
                os.unlink(tmp)
            except OSError:
                pass
        if interim_written and not replaced_any and restorable:  # put the old manifest back
            _restore_manifest(root / MANIFEST, old_manifest, mode)
        _remove_made(made, stop_at_first_failure=False)
        raise


def _replace_file(path: Path, data: bytes, mode: int) -> None:
    """Atomically replace (or create) ``path`` with ``data``."""
    tmp = _write_temp(path, data, mode)
    try:
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _read_regular(path: Path) -> bytes | None:
    """Return the bytes of ``path`` if it is a regular file (not a symlink), else None."""
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return None
        with open(path, "rb") as fh:
            return fh.read()
    except OSError:
        return None


def _restore_manifest(path: Path, old: bytes | None, mode: int) -> None:
    """Put back the manifest a failed run replaced before changing anything else."""
    try:
        if old is None:
            os.unlink(path)
        else:
            _replace_file(path, old, mode)
    except OSError:
        pass  # the interim manifest left in place is valid too
