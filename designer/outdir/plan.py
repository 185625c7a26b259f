"""Inspect a ``--out`` folder: the refusal rules, the manifest, what a write does.

See :mod:`bottomfollow.designer.outdir` for the rules.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import NamedTuple

MANIFEST = ".bottomfollow-manifest.json"
"""Name of the manifest bottomfollow writes into every output folder."""

_TOOL = "bottomfollow"
_FORMAT = 1
_NOTE = (
    "bottomfollow wrote the files listed here ('commands' names the command of each); a "
    "later run of the same command into this folder may replace or remove its own files "
    "while they are unchanged, and never touches any other file."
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
        Names in ``ours`` written by this command that the new output no longer contains
        (to be removed).
    owner : dict of str to str
        Command that wrote each name of ``ours``.
    kept : list of str
        Names in ``ours`` of other commands (or inputs) that stay as they are, and listed.
    """

    root: Path
    create: bool
    ours: dict[str, str]
    stale: list[str]
    owner: dict[str, str]
    kept: list[str]


@dataclass(frozen=True)
class OutputPlan:
    """What writing an output folder does (:func:`check_output_dir`).

    Attributes
    ----------
    create : bool
        The folder is new.
    replaced : dict of str to str
        Files bottomfollow wrote before that the new output replaces (name -> command
        that wrote them).
    removed : list of str
        Files this command wrote before that its new output no longer contains.
    kept : dict of str to str
        Files of other commands (name -> command) that are kept beside the new output.
    """

    create: bool
    replaced: dict[str, str]
    removed: list[str]
    kept: dict[str, str]

    def describe(self, command: str) -> list[str]:
        """One line for each kind of change that concerns an existing file (may be empty)."""
        lines = []
        if self.replaced:
            by = sorted(set(self.replaced.values()))
            lines.append(f"replaced {_names(self.replaced)} (written by an earlier "
                         f"`bottomfollow {'/'.join(by)}`)")
        if self.removed:
            lines.append(f"removed {_names(self.removed)} (an earlier `bottomfollow {command}` "
                         "wrote it; this run does not)")
        if self.kept:
            by = sorted(set(self.kept.values()))
            lines.append(f"kept {_names(self.kept)} beside it (the results of "
                         f"`bottomfollow {'/'.join(by)}`)")
        return lines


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


def _read_manifest(root: Path) -> dict[str, tuple[set[str], str]] | None:
    """Read the manifest in ``root``.

    Returns
    -------
    dict of str to (set of str, str) or None
        For each listed name, the SHA-256 digests that count as bottomfollow's own (a
        manifest left by an interrupted run also lists the digests it was writing) and the
        command that wrote it (a manifest without ``commands`` names one command for all);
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
    commands = data.get("commands", {})
    if files is None or pending is None or not isinstance(commands, dict):
        return None
    table: dict[str, tuple[set[str], str]] = {}
    for digests in (files, pending):
        for name, digest in digests.items():
            by = commands.get(name, data["command"])
            if not isinstance(by, str):
                return None
            table.setdefault(name, (set(), by))[0].add(digest)
    return table


def _manifest_bytes(command: str, files: Mapping[str, str], owner: Mapping[str, str],
                    pending: Mapping[str, str]) -> bytes:
    """Serialise a manifest deterministically (sorted keys, no timestamps).

    ``owner`` names the command of each file of ``files`` (default ``command``)."""
    doc: dict[str, object] = {
        "tool": _TOOL,
        "format": _FORMAT,
        "command": command,
        "note": _NOTE,
        "files": dict(files),
        "commands": {name: owner.get(name, command) for name in files},
    }
    if pending:
        doc["pending"] = dict(pending)
    return (json.dumps(doc, indent=2, sort_keys=True, ensure_ascii=True) + "\n").encode("ascii")


# --------------------------------------------------------------------------- checks


def _inspect(out: str | os.PathLike[str], names: Iterable[str] | None, force: bool,
             command: str | None = None, inputs: Sequence[str | os.PathLike[str]] = ()) -> _Plan:
    """Apply every refusal rule to ``out`` and say how to write it (writes nothing).

    Parameters
    ----------
    out : str or path-like
        The ``--out`` folder.
    names : iterable of str or None
        The names about to be written; None when not known yet (collision checks skipped).
    force : bool
        ``--force`` was given.
    command : str or None
        The command about to write (None: any listed file counts as its own).
    inputs : sequence of path-like
        The command's input files (never overwritten or removed).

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
        return _inspect_at(root, shown, None if names is None else list(names), force, command,
                           _inputs_in(root, inputs))
    except PermissionError as exc:
        where = _show(exc.filename) if exc.filename else shown
        raise OutputDirError(f"--out {shown}: cannot inspect the output folder {where}: "
                             f"{exc.strerror}") from exc


def _inputs_in(root: Path, inputs: Sequence[str | os.PathLike[str]]) -> set[str]:
    """The names, relative to ``root``, of the input files that lie inside ``root``."""
    out: set[str] = set()
    real_root = os.path.realpath(root)
    for path in inputs:
        real = os.path.realpath(path)
        if real.startswith(real_root.rstrip(os.sep) + os.sep):
            out.add(PurePosixPath(*Path(os.path.relpath(real, real_root)).parts).as_posix())
        # a symlinked input is protected under the name it was given too
        given = os.path.abspath(path)
        if given.startswith(str(root).rstrip(os.sep) + os.sep):
            out.add(PurePosixPath(*Path(os.path.relpath(given, root)).parts).as_posix())
    return out


def _writable(folder: Path, shown: str, what: str) -> None:
    """Refuse ``folder`` unless a folder can be created in it (by trying, and undoing it)."""
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".bottomfollow-probe-", dir=folder))
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise OutputDirError(f"--out {shown}: cannot {what}: {_show(folder)}: {reason}") from exc


def _inspect_at(root: Path, shown: str, names: list[str] | None, force: bool,
                command: str | None, inputs: set[str]) -> _Plan:
    """Body of :func:`_inspect` (``root`` absolute, ``shown`` for messages)."""
    head = f"--out {shown}"
    if not os.path.lexists(root):
        for ancestor in root.parents:
            if os.path.lexists(ancestor):
                if not ancestor.is_dir():
                    raise OutputDirError(
                        f"{head}: cannot create the output folder: {_show(ancestor)} "
                        "is not a folder"
                    )
                _writable(ancestor, shown, "create the output folder")
                break
        return _Plan(root, True, {}, [], {}, [])
    if not root.is_dir():  # follows a symlink to a folder; a dangling one is refused
        raise OutputDirError(
            f"{head}: exists and is not a folder; refusing to replace it (even with --force)"
        )
    _writable(root, shown, "write into the output folder")
    entries = os.listdir(root)
    if _probe(root, MANIFEST) in ("dir", "blocked"):
        raise OutputDirError(
            f"{head}: cannot write the manifest {MANIFEST!r}: a folder of that name exists "
            "(even with --force)"
        )
    new = set(names or ())
    clash = sorted(new & inputs)
    if clash:
        raise OutputDirError(
            f"{head}: {_names(clash)} is this command's input; refusing to overwrite it "
            "(even with --force); write to another --out"
        )
    listed = _read_manifest(root) if entries else None
    if entries and listed is None:
        if not force:
            raise OutputDirError(
                f"{head}: folder is not empty and was not written by bottomfollow "
                f"(holds {_names(entries)}); refusing to write into it "
                "(--force writes anyway and deletes nothing)"
            )
        listed = {}
    listed = listed or {}

    def mine(name: str) -> bool:
        return command is None or listed[name][1] == command

    ours: dict[str, str] = {}
    changed: list[str] = []
    for name, (digests, _by) in listed.items():
        kind = _probe(root, name)
        if kind in ("absent", "blocked"):
            continue  # nothing of ours is there
        if kind == "file":
            digest = _sha256_file(root / name)
            if digest in digests:
                ours[name] = digest
                continue
        if name in new or (mine(name) and name not in inputs):
            changed.append(name)  # would be replaced or removed
    if changed and not force:
        raise OutputDirError(
            f"{head}: {_names(changed)} changed since bottomfollow wrote it; refusing to "
            "replace or remove it (--force overwrites it, or keeps it if no longer output)"
        )
    theirs = sorted(n for n in new if n in ours and not mine(n))
    if theirs and not force:
        by = sorted({listed[n][1] for n in theirs})
        raise OutputDirError(
            f"{head}: {_names(theirs)} holds the results of `bottomfollow {'/'.join(by)}`; "
            "refusing to overwrite another command's results (use another --out, or --force)"
        )

    foreign: list[str] = []
    for name in new:
        kind = _probe(root, name)
        if kind == "blocked":
            raise OutputDirError(
                f"{head}: cannot write {name!r}: a parent of it is a file or a symlink "
                "(even with --force)"
            )
        if kind == "dir":
            raise OutputDirError(
                f"{head}: cannot write {name!r}: a folder of that name exists (even with --force)"
            )
        if kind != "absent" and name not in ours and name not in listed:
            foreign.append(name)
    if foreign and not force:
        raise OutputDirError(
            f"{head}: {_names(foreign)} exists and was not written by bottomfollow; "
            "refusing to overwrite it (--force overwrites)"
        )
    owner = {n: listed[n][1] for n in ours}
    if names is None:
        return _Plan(root, False, ours, [], owner, [])
    stale = sorted(n for n in ours if n not in new and mine(n) and n not in inputs)
    kept = sorted(n for n in ours if n not in new and n not in stale)
    return _Plan(root, False, ours, stale, owner, kept)


def check_output_dir(
    out: str | os.PathLike[str],
    *,
    force: bool = False,
    names: Iterable[str] | None = None,
    command: str | None = None,
    inputs: Sequence[str | os.PathLike[str]] = (),
) -> OutputPlan:
    """Apply the refusal rules of :func:`write_output_dir` without writing anything.

    Lets a slow command fail fast, before minutes of work (an unwritable place included).
    Without ``names`` the checks that depend on the output's file names (collisions with
    user files, other commands' results and inputs) are skipped; :func:`write_output_dir`
    makes them all again.

    Parameters
    ----------
    out : str or path-like
        The ``--out`` folder (``"."`` is the current folder).
    force : bool, optional
        ``--force``: accept a folder holding files bottomfollow did not write, or changed,
        or another command's results of the same name.
    names : iterable of str, optional
        The relative names about to be written, if known.
    command : str, optional
        The command about to write (``"design"``, ...); None counts every file
        bottomfollow listed as the command's own.
    inputs : sequence of path-like, optional
        The command's input files: never overwritten or removed, even with ``force``.

    Returns
    -------
    OutputPlan
        What the write would replace, remove and keep (empty without ``names``).

    Raises
    ------
    OutputDirError
        ``out`` must not be written; the message is one line starting with ``--out DIR:``.
    ValueError
        A name is not a relative path inside ``out`` (a programming error).
    """
    checked = None if names is None else _check_names(names)
    plan = _inspect(out, checked, force, command, inputs)
    new = set(checked or ())
    return OutputPlan(
        create=plan.create,
        replaced={n: plan.owner[n] for n in sorted(new) if n in plan.ours},
        removed=list(plan.stale),
        kept={n: plan.owner[n] for n in plan.kept},
    )


