"""The generated C as firmware: the README's embedding example, a Cortex-M4F build,
and the refusal to build with -ffast-math.

Compilers that are missing are skipped with the package to install (CI installs
them: gcc, and Debian's gcc-arm-none-eabi with libnewlib-arm-none-eabi).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

import c_harness as ch

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ROOT / "generated"
ARM = ["-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-mthumb"]


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        pytest.skip(f"{name} not installed")
    return path


def _readme_c_examples() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```c\n(.*?)```", text, flags=re.S)
    found = [b for b in blocks if '#include "bf_controller.h"' in b]
    assert len(found) >= 2, "README lacks the C embedding examples (altimeter, echo sounder)"
    return found


@pytest.mark.parametrize("real", ["double", "float"])
def test_readme_example_compiles_as_written(real: str, tmp_path: Path) -> None:
    """The README's C blocks, unchanged, under the flags the README claims."""
    cc = _tool("gcc")
    flags = [*ch.STRICT_FLAGS, "-O2", "-I", str(GENERATED)]
    if real == "float":
        flags.append("-DBF_REAL_FLOAT")
    for i, block in enumerate(_readme_c_examples()):
        (tmp_path / f"example{i}.c").write_text(block, encoding="utf-8")
        proc = subprocess.run([cc, *flags, "-c", str(tmp_path / f"example{i}.c"), "-o",
                               str(tmp_path / f"example{i}.o")], capture_output=True, text=True)
        assert proc.returncode == 0 and not proc.stderr.strip(), (i, proc.stderr)


@pytest.mark.parametrize("real", ["double", "float"])
def test_cortex_m4f_build(real: str, tmp_path: Path) -> None:
    """arm-none-eabi-gcc for a Cortex-M4F, strict flags; float uses only the FPU."""
    cc = _tool("arm-none-eabi-gcc")
    nm = _tool("arm-none-eabi-nm")
    obj = tmp_path / "bf_controller.o"
    flags = [*ARM, *ch.STRICT_FLAGS, "-O2"]
    if real == "float":
        flags.append("-DBF_REAL_FLOAT")
    proc = subprocess.run([cc, *flags, "-c", str(GENERATED / "bf_controller.c"), "-o",
                           str(obj)], capture_output=True, text=True)
    assert proc.returncode == 0 and not proc.stderr.strip(), proc.stderr
    undefined = set(re.findall(r"\s+U (\w+)", subprocess.run(
        [nm, str(obj)], capture_output=True, text=True, check=True).stdout))
    # only libm, and in float no software double-precision helpers (__aeabi_d*, *2d)
    soft_double = {s for s in undefined if s.startswith("__aeabi_d") or s.endswith("2d")}
    libm = undefined - soft_double
    assert libm <= ch.LIBM, libm - ch.LIBM
    if real == "float":
        assert not soft_double, soft_double
        assert not libm & {"sin", "cos", "atan2", "sqrt", "fmod"}, libm


def test_fast_math_is_refused(tmp_path: Path) -> None:
    """The NaN guards need IEEE semantics: -ffast-math stops the build with #error."""
    cc = _tool("gcc")
    proc = subprocess.run([cc, "-std=c99", "-O2", "-ffast-math", "-c",
                           str(GENERATED / "bf_controller.c"), "-o", str(tmp_path / "x.o")],
                          capture_output=True, text=True)
    assert proc.returncode != 0
    assert "-ffast-math" in proc.stderr and "#error" in proc.stderr
