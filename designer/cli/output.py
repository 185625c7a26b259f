"""Write a ``--out DIR`` output folder without ever destroying a user's file.

Public rule of the command line: ``--out DIR`` never deletes or overwrites a file that
bottomfollow did not write. A folder that holds anything else is refused (exit 2) unless
``--force``, and a failure never leaves a half-written output folder behind.

bottomfollow leaves a manifest, :data:`MANIFEST`, in every folder it writes. It lists each
file written with its SHA-256, so a later run can tell its own, unmodified files (which it
may replace or remove) from everything else (which it never touches without ``--force``,
and never deletes at all).

The rules, for ``out``:

* does not exist: the folder (and missing parents) is created by writing everything into
  a temporary sibling folder that is then renamed into place; its mode comes from the
  umask like any ``mkdir``.
* exists and is not a folder (a file, a symlink to a file, a dangling symlink, ...):
  refused, even with ``force``.
* an empty folder: written into.
* a folder with a valid manifest: listed files that still have their recorded SHA-256 are
  replaced, or removed when the new output no longer contains them. A listed file the
  user changed is refused unless ``force``; with ``force`` it is overwritten when the new
  output contains it and otherwise left in place (no longer listed). Files not listed are
  never touched; a new output name that collides with one is refused unless ``force``.
* a non-empty folder without a valid manifest: refused unless ``force``; with ``force``
  the files are written (same-named files overwritten) and nothing is deleted.

Whatever the case, a name that is a folder, or whose parent is a file or a symlink inside
``out``, is refused even with ``force`` (writing it would need a deletion, or could write
outside ``out``). Every refusal happens before anything is written. The mode of a folder
that already existed (``--out .``) is never changed.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path, PurePosixPath
from typing import NamedTuple

__all__ = ["MANIFEST", "OutputDirError", "check_output_dir", "write_output_dir"]

MANIFEST = ".bottomfollow-manifest.json"
"""Name of the manifest bottomfollow writes into every output folder."""

_TOOL = "bottomfollow"
_FORMAT = 1
_NOTE = (
    "bottomfollow wrote the files listed here; its next run into this folder may replace "
    "or remove them while they are unchanged, and never touches any other file."
)
_HEX = frozenset("0123456789abcdef")
_SHOW_MAX = 3  # names quoted in one refusal message


class OutputDirError(ValueError):
    """An output folder bottomfollow refuses to write (the CLI prints ``error: ...``, exit 2).

    The message is one line naming the path and the reason.
    """


class _Plan(NamedTuple):
    """What :func:`_inspect` found out about ``out``.

    Attributes
    ----------
    root : Path
        Absolute path of ``out``.
    create : bool
        ``out`` does not exist and is to be created.
    ours : dict of str to str
        Listed files that still hold the SHA-256 the manifest recorded (name -> hex digest).
    stale : list of str
        Names in ``ours`` the new output no longer contains (to be removed).
    """

    root: Path
    create: bool
    ours: dict[str, str]
    stale: list[str]


# --------------------------------------------------------------------------- helpers


def _show(path: object) -> str:
    """Return ``path`` for a one-line message (quoted when it holds unprintable characters)."""
    s = os.fspath(path) if isinstance(path, os.PathLike) else str(path)
    return s if s.isprintable() else repr(s)


def _names(names: Iterable[str]) -> str:
    """Return up to a few names, quoted, for a message."""
    names = sorted(names)
    shown = ", ".join(repr(n) for n in names[:_SHOW_MAX])
    more = len(names) - _SHOW_MAX
    return shown + (f" and {more} more" if more > 0 else "")


def _check_name(name: object) -> str:
    """Validate one output file name and return it.

    Parameters
    ----------
    name : object
        A relative POSIX path such as ``"main.c"`` or ``"figs/a.png"``.

    Returns
    -------
    str
        ``name``, unchanged.

    Raises
    ------
    TypeError
        ``name`` is not a string.
    ValueError
        ``name`` is empty, absolute, not in canonical form, holds ``.``, ``..``, a
        backslash or a NUL, or is the manifest's name.
    """
    if not isinstance(name, str):
        raise TypeError(f"output file name must be a str, not {type(name).__name__}")
    parts = PurePosixPath(name).parts
    if (
        not name
        or "\0" in name
        or "\\" in name
        or name.startswith("/")
        or "/".join(parts) != name
        or any(p in (".", "..") for p in parts)
    ):
        raise ValueError(f"bad output file name {name!r}: must be a relative path inside --out")
    if name == MANIFEST:
        raise ValueError(f"output file name {name!r} is reserved for the manifest")
    return name


def _check_names(names: Iterable[object]) -> list[str]:
    """Validate all output names, including that no name is a parent folder of another."""
    checked = [_check_name(n) for n in names]
    as_file = set(checked)
    for name in checked:
        parts = name.split("/")
        for i in range(1, len(parts)):
            parent = "/".join(parts[:i])
            if parent in as_file:
                raise ValueError(f"output file name {parent!r} is also the folder of {name!r}")
    return checked


def _encode(content: object, name: str) -> bytes:
    """Return the bytes to write for one file (``str`` is encoded as UTF-8)."""
    if isinstance(content, str):
        return content.encode("utf-8")
    if isinstance(content, bytes | bytearray | memoryview):
        return bytes(content)
    raise TypeError(f"content of {name!r} must be str or bytes, not {type(content).__name__}")


def _umask() -> int:
    """Return the process umask (without changing it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _sha256_file(path: Path) -> str:
    """Return the SHA-256 hex digest of a regular file (without following a symlink)."""
    h = hashlib.sha256()
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    try:
        while chunk := os.read(fd, 1 << 20):
            h.update(chunk)
    finally:
        os.close(fd)
    return h.hexdigest()


def _probe(root: Path, name: str) -> str:
    """Say what is at ``root / name`` without following any symlink inside ``root``.

    Returns
    -------
    str
        ``"absent"``; ``"file"`` (a regular file); ``"dir"``; ``"other"`` (a symlink, a
        FIFO, ...); or ``"blocked"`` (a parent inside ``root`` is a file or a symlink).
    """
    parts = name.split("/")
    cur = root
    for part in parts[:-1]:
        cur = cur / part
        try:
            st = os.lstat(cur)
        except FileNotFoundError:
            return "absent"
        if not stat.S_ISDIR(st.st_mode):
            return "blocked"
    try:
        st = os.lstat(root / name)
    except FileNotFoundError:
        return "absent"
    if stat.S_ISREG(st.st_mode):
        return "file"
    if stat.S_ISDIR(st.st_mode):
        return "dir"
    return "other"


def _valid_digests(obj: object) -> dict[str, str] | None:
    """Return a manifest's ``{name: sha256}`` table, or None if it is malformed."""
    if not isinstance(obj, dict):
        return None
    for name, digest in obj.items():
        try:
            _check_name(name)
        except (TypeError, ValueError):
            return None
        if not (isinstance(digest, str) and len(digest) == 64 and set(digest) <= _HEX):
            return None
    return obj


def _read_manifest(root: Path) -> dict[str, set[str]] | None:
    """Read the manifest in ``root``.

    Returns
    -------
    dict of str to set of str or None
        For each listed name, the SHA-256 digests that count as bottomfollow's own (a
        manifest left by an interrupted run also lists the digests it was writing);
        None if there is no manifest, or it is not a regular file, not JSON, or not
        bottomfollow's.
    """
    path = root / MANIFEST
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return None
        with open(path, "rb") as fh:
            data = json.loads(fh.read(64 << 20))
    except (OSError, ValueError):
        return None
    if not (
        isinstance(data, dict)
        and data.get("tool") == _TOOL
        and data.get("format") == _FORMAT
        and isinstance(data.get("command"), str)
    ):
        return None
    files = _valid_digests(data.get("files"))
    pending = _valid_digests(data.get("pending", {}))
    if files is None or pending is None:
        return None
    table: dict[str, set[str]] = {}
    for digests in (files, pending):
        for name, digest in digests.items():
            table.setdefault(name, set()).add(digest)
    return table


def _manifest_bytes(command: str, files: Mapping[str, str], pending: Mapping[str, str]) -> bytes:
    """Serialise a manifest deterministically (sorted keys, no timestamps)."""
    doc: dict[str, object] = {
        "tool": _TOOL,
        "format": _FORMAT,
        "command": command,
        "note": _NOTE,
        "files": dict(files),
    }
    if pending:
        doc["pending"] = dict(pending)
    return (json.dumps(doc, indent=2, sort_keys=True, ensure_ascii=True) + "\n").encode("ascii")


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


# --------------------------------------------------------------------------- checks


def _inspect(out: str | os.PathLike[str], names: Iterable[str] | None, force: bool) -> _Plan:
    """Apply every refusal rule to ``out`` and say how to write it (writes nothing).

    Parameters
    ----------
    out : str or path-like
        The ``--out`` folder.
    names : iterable of str or None
        The names about to be written; None when not known yet (collision checks skipped).
    force : bool
        ``--force`` was given.

    Returns
    -------
    _Plan
        How to write ``out``.

    Raises
    ------
    OutputDirError
        ``out`` must not be written.
    """
    shown = _show(out)
    if os.fspath(out) == "":
        raise OutputDirError("--out: the output folder name is empty")
    root = Path(os.path.abspath(out))
    try:
        return _inspect_at(root, shown, None if names is None else list(names), force)
    except PermissionError as exc:
        where = _show(exc.filename) if exc.filename else shown
        raise OutputDirError(f"{where}: cannot inspect the output folder: {exc.strerror}") from exc


def _inspect_at(root: Path, shown: str, names: list[str] | None, force: bool) -> _Plan:
    """Body of :func:`_inspect` (``root`` absolute, ``shown`` for messages)."""
    if not os.path.lexists(root):
        for ancestor in root.parents:
            if os.path.lexists(ancestor):
                if not ancestor.is_dir():
                    raise OutputDirError(
                        f"{shown}: cannot create the output folder: {_show(ancestor)} "
                        "is not a folder"
                    )
                break
        return _Plan(root, True, {}, [])
    if not root.is_dir():  # follows a symlink to a folder; a dangling one is refused
        raise OutputDirError(
            f"{shown}: exists and is not a folder; refusing to replace it (even with --force)"
        )
    entries = os.listdir(root)
    if _probe(root, MANIFEST) in ("dir", "blocked"):
        raise OutputDirError(
            f"{shown}: cannot write the manifest {MANIFEST!r}: a folder of that name exists "
            "(even with --force)"
        )
    new = set(names or ())
    listed = _read_manifest(root) if entries else None
    if entries and listed is None:
        if not force:
            raise OutputDirError(
                f"{shown}: folder is not empty and was not written by bottomfollow "
                f"(holds {_names(entries)}); refusing to write into it "
                "(--force writes anyway and deletes nothing)"
            )
        listed = {}
    listed = listed or {}

    ours: dict[str, str] = {}
    changed: list[str] = []
    for name, digests in listed.items():
        kind = _probe(root, name)
        if kind in ("absent", "blocked"):
            continue  # nothing of ours is there
        if kind == "file":
            digest = _sha256_file(root / name)
            if digest in digests:
                ours[name] = digest
                continue
        changed.append(name)
    if changed and not force:
        raise OutputDirError(
            f"{shown}: {_names(changed)} changed since bottomfollow wrote it; refusing to "
            "replace or remove it (--force overwrites it, or keeps it if no longer output)"
        )

    foreign: list[str] = []
    for name in new:
        kind = _probe(root, name)
        if kind == "blocked":
            raise OutputDirError(
                f"{shown}: cannot write {name!r}: a parent of it is a file or a symlink "
                "(even with --force)"
            )
        if kind == "dir":
            raise OutputDirError(
                f"{shown}: cannot write {name!r}: a folder of that name exists (even with --force)"
            )
        if kind != "absent" and name not in ours and name not in listed:
            foreign.append(name)
    if foreign and not force:
        raise OutputDirError(
            f"{shown}: {_names(foreign)} exists and was not written by bottomfollow; "
            "refusing to overwrite it (--force overwrites)"
        )
    stale = sorted(n for n in ours if n not in new) if names is not None else []
    return _Plan(root, False, ours, stale)


def check_output_dir(
    out: str | os.PathLike[str],
    *,
    force: bool = False,
    names: Iterable[str] | None = None,
) -> None:
    """Apply the refusal rules of :func:`write_output_dir` without writing anything.

    Lets a slow command fail fast, before minutes of work. Without ``names`` the checks
    that depend on the output's file names (collisions with user files) are skipped;
    :func:`write_output_dir` makes them all again.

    Parameters
    ----------
    out : str or path-like
        The ``--out`` folder (``"."`` is the current folder).
    force : bool, optional
        ``--force``: accept a folder holding files bottomfollow did not write, or changed.
    names : iterable of str, optional
        The relative names about to be written, if known.

    Raises
    ------
    OutputDirError
        ``out`` must not be written; the message is one line naming the path and why.
    ValueError
        A name is not a relative path inside ``out`` (a programming error).
    """
    _inspect(out, None if names is None else _check_names(names), force)


# --------------------------------------------------------------------------- writing


def write_output_dir(
    out: str | os.PathLike[str],
    files: Mapping[str, str | bytes],
    *,
    command: str,
    force: bool = False,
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
        The command writing the folder (e.g. ``"design"``), recorded in the manifest.
    force : bool, optional
        ``--force``: overwrite same-named files bottomfollow did not write, or that were
        changed since. Nothing but bottomfollow's own unchanged files is ever deleted.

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
    plan = _inspect(out, names, force)
    manifest = _manifest_bytes(command, digests, {})
    if plan.create:
        _create_dir(plan.root, data, manifest)
    else:
        _update_dir(plan, data, digests, command, manifest)
    base = Path(out)
    return [base / name for name in names] + [base / MANIFEST]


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
        for folder in reversed(made):  # deepest first; only while empty
            try:
                os.rmdir(folder)
            except OSError:
                break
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
        interim = _manifest_bytes(command, plan.ours, digests)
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
        for folder in reversed(made):  # deepest first; only while empty
            try:
                os.rmdir(folder)
            except OSError:
                pass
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
