"""Test helpers: compile the generated C controller and drive it through ctypes.

``build_shared`` compiles ``bf_controller.c`` (plus a one-function shim that
reports ``sizeof(bf_controller)``) into a shared library with a given
compiler and flags; :class:`CController` wraps ``bf_init``/``bf_step``/
``bf_get_state`` for the double and the float (``-DBF_REAL_FLOAT``) builds.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bottomfollow.designer.controller.params import STATE_MEMBERS

#: Warning flags every generated file must pass.
STRICT_FLAGS = [
    "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion",
    "-Wdouble-promotion", "-Werror",
]

#: Added to every build whose results are compared with the Python reference bit for
#: bit (:func:`build_shared`): no fused multiply-adds, whatever the compiler's default
#: (clang contracts ``a * b + c`` by default on targets with FMA; the Python reference
#: rounds the product first).
BITWISE_FLAGS = ["-ffp-contract=off"]

#: libm functions the controller may call (both precisions; sincos is what
#: gcc fuses sin+cos into).
LIBM = {
    f + s
    for f in ("sqrt", "fabs", "sin", "cos", "tan", "atan", "atan2", "fmod", "sincos", "exp")
    for s in ("", "f")
}

_SHIM = (Path(__file__).resolve().parent / "csrc" / "sizeof_shim.c").read_text()


def compiler(name: str) -> str | None:
    """Path of compiler ``name`` (``gcc``, ``clang``) or None."""
    return shutil.which(name)


def write_sources(files: Mapping[str, str], directory: Path) -> Path:
    """Write rendered files (name -> text) into ``directory``; return it."""
    directory.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (directory / name).write_text(text, encoding="utf-8")
    return directory


def _run(cmd: Sequence[str]) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(list(cmd), capture_output=True, text=True, check=False)
    if proc.returncode != 0 or proc.stderr.strip():
        raise RuntimeError(
            f"command failed or warned: {' '.join(cmd)}\n{proc.stdout}\n{proc.stderr}"
        )
    return proc


def compile_object(src: Path, cc: str, out: Path, real: str = "double",
                   opt: str = "-O2", extra: Sequence[str] = ()) -> Path:
    """Compile ``src/bf_controller.c`` to an object with :data:`STRICT_FLAGS`.

    Raises
    ------
    RuntimeError
        On any error or any diagnostic on stderr (warnings are errors anyway).
    """
    defs = ["-DBF_REAL_FLOAT"] if real == "float" else []
    _run([cc, *STRICT_FLAGS, opt, *defs, *extra, "-I", str(src), "-c",
          str(src / "bf_controller.c"), "-o", str(out)])
    return out


def build_shared(src: Path, cc: str, out_dir: Path, real: str = "double",
                 opt: str = "-O2") -> Path:
    """Build ``libbf_<cc>_<real>.so`` from the sources in ``src`` (with the shim), with
    :data:`STRICT_FLAGS` and :data:`BITWISE_FLAGS` (the C-vs-Python tests compare it bit
    for bit in double)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    shim = out_dir / "bf_test_shim.c"
    shim.write_text(_SHIM, encoding="utf-8")
    lib = out_dir / f"libbf_{Path(cc).name}_{real}{opt}.so"
    defs = ["-DBF_REAL_FLOAT"] if real == "float" else []
    _run([cc, *STRICT_FLAGS, *BITWISE_FLAGS, opt, *defs, "-fPIC", "-shared", "-I", str(src),
          str(src / "bf_controller.c"), str(shim), "-o", str(lib), "-lm"])
    return lib


def nm_symbols(obj: Path) -> list[tuple[str, str]]:
    """``(type letter, name)`` of every symbol of an object file (``nm``)."""
    proc = _run(["nm", str(obj)])
    out = []
    for line in proc.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2:
            out.append((parts[-2], parts[-1]))
    return out


class CController:
    """ctypes wrapper of one compiled controller library.

    Parameters
    ----------
    lib_path : Path
        Shared library from :func:`build_shared`.
    real : {"double", "float"}
        The ``bf_real`` of the build.
    params : dict
        The design's :func:`controller_params` (the struct's members and lengths).
    """

    def __init__(self, lib_path: Path, real: str, params: dict[str, Any]) -> None:
        self.lib = ctypes.CDLL(str(lib_path))
        self.real = real
        self.ctype = ctypes.c_float if real == "float" else ctypes.c_double
        self.np_dtype = np.float32 if real == "float" else np.float64
        rp = ctypes.POINTER(self.ctype)
        lib = self.lib
        lib.bf_test_sizeof.restype = ctypes.c_size_t
        lib.bf_test_sizeof.argtypes = []
        lib.bf_init.restype = None
        lib.bf_init.argtypes = [ctypes.c_void_p, self.ctype, self.ctype]
        lib.bf_step.restype = ctypes.c_int
        lib.bf_step.argtypes = [ctypes.c_void_p, self.ctype, self.ctype, ctypes.c_int, rp, rp]
        lib.bf_init_range.restype = None
        lib.bf_init_range.argtypes = [ctypes.c_void_p, self.ctype, self.ctype, self.ctype]
        lib.bf_step_range.restype = ctypes.c_int
        lib.bf_step_range.argtypes = [ctypes.c_void_p, self.ctype, self.ctype, ctypes.c_int,
                                      self.ctype, rp, rp]
        lib.bf_get_state.restype = None
        lib.bf_get_state.argtypes = [ctypes.c_void_p, rp, ctypes.c_size_t]
        lib.bf_version.restype = ctypes.c_char_p
        lib.bf_version.argtypes = []
        self.size = int(lib.bf_test_sizeof())
        self.buf = ctypes.create_string_buffer(self.size + 64)
        addr = ctypes.addressof(self.buf)
        self.ptr = ctypes.c_void_p(addr + (-addr) % 16)  # 16-byte aligned
        n_state = 3 + int(params["n_xi"])
        self.n_state = n_state
        self.members = [(m["name"], m["ctype"], m["dim"], int(m["length"]))
                        for m in params["state"]]
        if [m[0] for m in self.members] != [m[0] for m in STATE_MEMBERS]:
            raise RuntimeError("params['state'] does not list STATE_MEMBERS")

        types = {"bf_real": self.ctype, "uint32_t": ctypes.c_uint32}
        fields: list[tuple[str, Any]] = []
        for name, ctype, dim, length in self.members:  # the list the template declares
            base = types[ctype]
            fields.append((name, base if not dim else base * length))

        class _Struct(ctypes.Structure):
            _fields_ = fields

        if ctypes.sizeof(_Struct) != self.size:
            raise RuntimeError(f"struct layout mismatch: {ctypes.sizeof(_Struct)} != {self.size}")
        self.struct = _Struct.from_address(int(self.ptr.value or 0))
        self._u = self.ctype()
        self._q = self.ctype()
        self._eta = (self.ctype * n_state)()

    def init(self, depth: float, altitude: float) -> None:
        """``bf_init``."""
        self.lib.bf_init(self.ptr, depth, altitude)

    def step(self, depth: float, altitude: float, fresh: int | bool) -> tuple[float, float, int]:
        """``bf_step`` -> ``(u_ref, q_ref, flags)``."""
        flags = self.lib.bf_step(self.ptr, depth, altitude, int(bool(fresh)),
                                 ctypes.byref(self._u), ctypes.byref(self._q))
        return float(self._u.value), float(self._q.value), int(flags)

    def init_range(self, depth: float, rng: float, pitch: float) -> None:
        """``bf_init_range``."""
        self.lib.bf_init_range(self.ptr, depth, rng, pitch)

    def step_range(self, depth: float, rng: float, fresh: int | bool, pitch: float
                   ) -> tuple[float, float, int]:
        """``bf_step_range`` -> ``(u_ref, q_ref, flags)``."""
        flags = self.lib.bf_step_range(self.ptr, depth, rng, int(bool(fresh)), pitch,
                                       ctypes.byref(self._u), ctypes.byref(self._q))
        return float(self._u.value), float(self._q.value), int(flags)

    def state(self) -> np.ndarray:
        """``bf_get_state``: ``[eta1, eta2]``."""
        self.lib.bf_get_state(self.ptr, self._eta, self.n_state)
        return np.array(self._eta[:], dtype=float)

    def poke(self, index: int, value: float) -> None:
        """Overwrite state entry ``index`` of ``[eta1, eta2]``."""
        if index < 3:
            self.struct.eta1[index] = value
        else:
            self.struct.eta2[index - 3] = value

    def snapshot(self) -> dict[str, object]:
        """The whole struct, keyed like ``ReferenceController.snapshot``."""
        out: dict[str, object] = {}
        for name, ctype, dim, _ in self.members:
            v = getattr(self.struct, name)
            out[name] = list(v) if dim else (int(v) if ctype == "uint32_t" else v)
        return out

    def version(self) -> str:
        """``bf_version()``."""
        return bytes(self.lib.bf_version()).decode("ascii")
