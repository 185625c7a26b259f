"""``--out DIR`` never deletes or overwrites a file bottomfollow did not write."""

from __future__ import annotations

import hashlib
import json
import os
import stat
from collections.abc import Iterator
from pathlib import Path

import pytest

from bottomfollow.designer import outdir as output

MANIFEST = output.MANIFEST
OutputDirError = output.OutputDirError
write = output.write_output_dir
check = output.check_output_dir

FILES: dict[str, str | bytes] = {
    "main.c": "int main(void) { return 0; }\n",
    "design.json": '{"ok": true}\n',
    "figs/a.png": b"\x89PNG\r\n\x1a\n\x00\xff",
}


@pytest.fixture
def umask022() -> Iterator[None]:
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


def mode(path: Path) -> int:
    return stat.S_IMODE(os.lstat(path).st_mode)


def snapshot(root: Path) -> dict[str, tuple[bytes | None, int]]:
    """Every entry below ``root``: relative name -> (bytes or None for a folder, mode)."""
    out: dict[str, tuple[bytes | None, int]] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            p = Path(dirpath) / d
            out[str(p.relative_to(root))] = (None, mode(p))
        for f in filenames:
            p = Path(dirpath) / f
            out[str(p.relative_to(root))] = (p.read_bytes(), mode(p))
    return out


def manifest(root: Path) -> dict:
    return json.loads((root / MANIFEST).read_text())


def leftovers(root: Path) -> list[str]:
    return sorted(str(p) for p in root.rglob("*.tmp-*"))


# --------------------------------------------------------------------------- new folder


@pytest.mark.parametrize(
    ("umask", "dmode", "fmode"), [(0o022, 0o755, 0o644), (0o077, 0o700, 0o600)]
)
def test_new_folder_files_manifest_modes(tmp_path: Path, umask: int, dmode: int, fmode: int):
    out = tmp_path / "a" / "b" / "out"
    old = os.umask(umask)
    try:
        written = write(out, FILES, command="design")
    finally:
        os.umask(old)
    assert written == [out / n for n in FILES] + [out / MANIFEST]
    assert (out / "main.c").read_text() == FILES["main.c"]
    assert (out / "figs/a.png").read_bytes() == FILES["figs/a.png"]
    m = manifest(out)
    assert m["tool"] == "bottomfollow" and m["command"] == "design"
    assert "pending" not in m
    assert m["files"] == {
        n: hashlib.sha256(c.encode() if isinstance(c, str) else c).hexdigest()
        for n, c in FILES.items()
    }
    for folder in (out, out / "figs", tmp_path / "a", tmp_path / "a" / "b"):
        assert mode(folder) == dmode, folder
    for name in [*FILES, MANIFEST]:
        assert mode(out / name) == fmode, name
    assert leftovers(tmp_path) == []
    assert sorted(os.listdir(tmp_path / "a" / "b")) == ["out"]


def test_empty_existing_folder(tmp_path: Path, umask022: None):
    out = tmp_path / "out"
    out.mkdir()
    os.chmod(out, 0o750)
    write(out, FILES, command="design")
    assert (out / "design.json").read_text() == FILES["design.json"]
    assert mode(out) == 0o750
    assert mode(out / "main.c") == 0o644
    assert leftovers(out) == []


def test_check_new_and_under_a_file(tmp_path: Path):
    check(tmp_path / "x" / "y")
    (tmp_path / "f").write_text("user")
    with pytest.raises(OutputDirError, match="not a folder"):
        check(tmp_path / "f" / "y")
    with pytest.raises(OutputDirError):
        write(tmp_path / "f" / "y", FILES, command="design", force=True)
    assert (tmp_path / "f").read_text() == "user"


# --------------------------------------------------------------------------- own folder


def test_rerun_replaces_and_removes_stale(tmp_path: Path):
    out = tmp_path / "out"
    write(out, {**FILES, "old.h": "stale\n", "sub/old.txt": "x"}, command="design")
    new = {**FILES, "main.c": "int main(void) { return 1; }\n"}
    write(out, new, command="design")
    assert (out / "main.c").read_text() == new["main.c"]
    assert not (out / "old.h").exists()
    assert not (out / "sub").exists()  # emptied by removing our stale file
    assert set(manifest(out)["files"]) == set(new)
    assert leftovers(out) == []


def test_user_file_beside_ours_survives(tmp_path: Path):
    out = tmp_path / "out"
    write(out, FILES, command="design")
    notes = out / "notes.txt"
    notes.write_bytes(b"mine\x00\xff\n")
    os.chmod(notes, 0o600)
    (out / "figs" / "mine.svg").write_text("<svg/>")
    write(out, {"main.c": "x\n"}, command="design")
    assert notes.read_bytes() == b"mine\x00\xff\n" and mode(notes) == 0o600
    assert (out / "figs" / "mine.svg").read_text() == "<svg/>"
    assert not (out / "figs" / "a.png").exists()
    assert "notes.txt" not in manifest(out)["files"]


def test_new_name_colliding_with_user_file(tmp_path: Path):
    out = tmp_path / "out"
    write(out, FILES, command="design")
    (out / "extra.h").write_text("user's\n")
    before = snapshot(out)
    with pytest.raises(OutputDirError, match="extra.h"):
        write(out, {**FILES, "extra.h": "generated\n"}, command="design")
    with pytest.raises(OutputDirError, match="extra.h"):
        check(out, names=["extra.h"])
    assert snapshot(out) == before
    write(out, {**FILES, "extra.h": "generated\n"}, command="design", force=True)
    assert (out / "extra.h").read_text() == "generated\n"


def test_modified_generated_file_refused_then_forced(tmp_path: Path):
    out = tmp_path / "out"
    write(out, FILES, command="design")
    (out / "main.c").write_text("/* my edit */\n")
    before = snapshot(out)
    with pytest.raises(OutputDirError, match="main.c") as err:
        write(out, FILES, command="design")
    assert "\n" not in str(err.value) and str(out) in str(err.value)
    with pytest.raises(OutputDirError):
        check(out)
    assert snapshot(out) == before
    write(out, FILES, command="design", force=True)
    assert (out / "main.c").read_text() == FILES["main.c"]
    write(out, FILES, command="design")  # ours again


def test_modified_stale_file_refused_and_kept_with_force(tmp_path: Path):
    out = tmp_path / "out"
    write(out, {**FILES, "old.h": "stale\n"}, command="design")
    (out / "old.h").write_text("edited\n")
    with pytest.raises(OutputDirError, match="old.h"):
        write(out, FILES, command="design")
    write(out, FILES, command="design", force=True)
    assert (out / "old.h").read_text() == "edited\n"
    assert "old.h" not in manifest(out)["files"]
    write(out, FILES, command="design")  # now simply a user file


def test_deleted_generated_file_is_fine(tmp_path: Path):
    out = tmp_path / "out"
    write(out, FILES, command="design")
    (out / "main.c").unlink()
    write(out, FILES, command="design")
    assert (out / "main.c").exists()


# --------------------------------------------------------------------------- foreign


def test_foreign_folder_refused_then_forced(tmp_path: Path):
    out = tmp_path / "proj"
    out.mkdir()
    (out / "main.c").write_text("user's main\n")
    (out / "README").write_text("readme\n")
    os.chmod(out, 0o751)
    before = snapshot(out)
    with pytest.raises(OutputDirError, match="not written by bottomfollow"):
        write(out, FILES, command="design")
    with pytest.raises(OutputDirError):
        check(out)
    assert snapshot(out) == before and mode(out) == 0o751
    check(out, force=True)
    write(out, FILES, command="design", force=True)
    assert (out / "main.c").read_text() == FILES["main.c"]  # same name: overwritten
    assert (out / "README").read_text() == "readme\n"  # anything else: kept
    assert mode(out) == 0o751


def test_invalid_manifest_counts_as_foreign(tmp_path: Path):
    out = tmp_path / "out"
    out.mkdir()
    (out / MANIFEST).write_text('{"tool": "other", "files": {}}')
    with pytest.raises(OutputDirError):
        write(out, FILES, command="design")


@pytest.mark.parametrize("kind", ["file", "symlink", "dangling"])
def test_out_is_not_a_folder(tmp_path: Path, kind: str):
    target = tmp_path / "target.c"
    target.write_bytes(b"user\x00data\n")
    out = tmp_path / "out"
    if kind == "file":
        out = target
    elif kind == "symlink":
        out.symlink_to(target)
    else:
        out.symlink_to(tmp_path / "nowhere")
    for force in (False, True):
        with pytest.raises(OutputDirError, match="not a folder"):
            write(out, FILES, command="design", force=force)
        with pytest.raises(OutputDirError):
            check(out, force=force)
    assert target.read_bytes() == b"user\x00data\n"
    assert os.path.lexists(out)
    assert sorted(os.listdir(tmp_path)) == sorted({"target.c", out.name})  # nothing added


def test_out_dot(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, umask022: None):
    monkeypatch.chdir(tmp_path)
    os.chmod(tmp_path, 0o711)
    (tmp_path / "main.c").write_text("user's main\n")
    before = snapshot(tmp_path)
    with pytest.raises(OutputDirError, match=r"^--out \.: "):
        write(".", FILES, command="design")
    with pytest.raises(OutputDirError):
        check(".")
    assert snapshot(tmp_path) == before and mode(tmp_path) == 0o711
    (tmp_path / "main.c").unlink()
    written = write(".", FILES, command="design")  # empty now
    assert written[0] == Path("main.c")
    assert mode(tmp_path) == 0o711
    write(".", FILES, command="design")  # own folder
    assert mode(tmp_path) == 0o711


def test_name_is_a_folder_refused_even_with_force(tmp_path: Path):
    out = tmp_path / "out"
    write(out, FILES, command="design")
    (out / "report.txt").mkdir()
    with pytest.raises(OutputDirError, match="folder"):
        write(out, {**FILES, "report.txt": "r"}, command="design", force=True)


def test_symlinked_subfolder_refused(tmp_path: Path):
    out = tmp_path / "out"
    outside = tmp_path / "outside"
    outside.mkdir()
    out.mkdir()
    (out / "figs").symlink_to(outside)
    with pytest.raises(OutputDirError, match="symlink"):
        write(out, FILES, command="design", force=True)
    assert list(outside.iterdir()) == []


# --------------------------------------------------------------------------- failures


def _fail_on_call(monkeypatch: pytest.MonkeyPatch, name: str, n: int) -> None:
    real = getattr(os, name)
    calls = {"n": 0}

    def fake(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == n:
            raise OSError(28, "No space left on device (simulated)")
        return real(*args, **kwargs)

    monkeypatch.setattr(os, name, fake)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_failure_new_folder_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, n: int):
    _fail_on_call(monkeypatch, "write", n)
    with pytest.raises(OSError, match="simulated"):
        write(tmp_path / "p" / "q" / "out", FILES, command="design")
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


def test_failure_on_rename_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    _fail_on_call(monkeypatch, "rename", 1)
    with pytest.raises(OSError, match="simulated"):
        write(tmp_path / "out", FILES, command="design")
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("n", [1, 2, 3])
def test_failure_in_existing_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, n: int):
    out = tmp_path / "out"
    write(out, {**FILES, "old.h": "stale\n"}, command="design")
    (out / "notes.txt").write_text("mine\n")
    before = snapshot(out)
    new = {"main.c": "v2\n", "new/deep/x.h": "x\n", "design.json": "{}\n"}
    _fail_on_call(monkeypatch, "replace", n)
    with pytest.raises(OSError, match="simulated"):
        write(out, new, command="design")
    monkeypatch.undo()
    assert leftovers(out) == []
    assert not (out / "new").exists()
    if n <= 2:  # failed before any file was replaced: the folder is as it was
        assert snapshot(out) == before
    # whatever happened, the folder still counts as ours: a plain re-run works
    write(out, new, command="design")
    assert (out / "notes.txt").read_text() == "mine\n"
    assert not (out / "old.h").exists()
    assert set(manifest(out)["files"]) == set(new)


def test_bad_content_type_writes_nothing(tmp_path: Path):
    out = tmp_path / "out"
    with pytest.raises(TypeError):
        write(out, {"a.c": "ok", "b.c": 42}, command="design")  # type: ignore[dict-item]
    assert not out.exists()
    out.mkdir()
    with pytest.raises(TypeError):
        write(out, {"a.c": "ok", "b.c": None}, command="design")  # type: ignore[dict-item]
    assert list(out.iterdir()) == []


# --------------------------------------------------------------------------- names, manifest


@pytest.mark.parametrize(
    "name",
    ["", "/etc/passwd", "../x", "a/../../x", "a/..", "./a", "a//b", "a/", ".", "a\\b", MANIFEST],
)
def test_bad_names(tmp_path: Path, name: str):
    with pytest.raises(ValueError):
        write(tmp_path / "out", {name: "x"}, command="design")
    with pytest.raises(ValueError):
        check(tmp_path / "out", names=[name])
    assert not (tmp_path / "out").exists()


def test_file_and_folder_of_same_name(tmp_path: Path):
    with pytest.raises(ValueError):
        write(tmp_path / "out", {"figs": "x", "figs/a.png": b""}, command="design")


def test_error_is_value_error_one_line(tmp_path: Path):
    out = tmp_path / "we\nird"
    out.mkdir()
    (out / "x\ny").write_text("u")
    with pytest.raises(ValueError) as err:
        write(out, FILES, command="design")
    assert isinstance(err.value, OutputDirError)
    assert "\n" not in str(err.value)


def test_manifest_is_deterministic(tmp_path: Path):
    a, b = tmp_path / "a", tmp_path / "b"
    write(a, FILES, command="design")
    write(b, dict(reversed(FILES.items())), command="design")
    assert (a / MANIFEST).read_bytes() == (b / MANIFEST).read_bytes()
    first = (a / MANIFEST).read_bytes()
    write(a, FILES, command="design")
    assert (a / MANIFEST).read_bytes() == first
    assert snapshot(a) == snapshot(b)
    text = first.decode()
    assert json.dumps(json.loads(text), indent=2, sort_keys=True) + "\n" == text
