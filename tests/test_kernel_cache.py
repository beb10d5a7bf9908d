"""The compiled kernels' cache is keyed by the sources' content: a copy of the same sources at
another path (a fresh clone, another venv) finds what was compiled; a changed source — even
one the step only calls, such as solvers.py — does not."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import sracomp
from sracomp.app.warm import warm_kernels
from sracomp.kinematics.arm import ArmModel

ASK = (
    "from sracomp.app.warm import kernels_cached\n"
    "from sracomp.kinematics.arm import ArmModel\n"
    "import sracomp\n"
    "print(sracomp.__file__, kernels_cached(ArmModel.builtin('gen3lite')))\n"
)


def _ask(src: Path) -> tuple[str, bool]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
    env["PYTHONPATH"] = str(src)
    out = subprocess.run([sys.executable, "-c", ASK], env=env, capture_output=True, text=True,
                         timeout=120, check=True).stdout.split()  # fmt: skip
    return out[0], out[1] == "True"


def test_a_copy_of_the_sources_elsewhere_finds_the_compiled_kernels(tmp_path):
    if os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("NUMBA_DISABLE_JIT") == "1":
        import pytest

        pytest.skip("numba's cache folder is set by the environment")
    warm_kernels(ArmModel.builtin("gen3lite"), lambda _text: None)  # compiled here, if not yet
    src = tmp_path / "clone" / "src"
    shutil.copytree(Path(sracomp.__file__).parent, src / "sracomp",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    for f in (src / "sracomp" / "compensation").glob("*.py"):
        os.utime(f, (1e9, 1e9))  # another modification time, as a fresh clone has
    where, cached = _ask(src)
    assert where.startswith(str(src)) and cached
    with (src / "sracomp" / "compensation" / "solvers.py").open("a") as f:
        f.write("\n# a change to a kernel the step calls\n")
    where, cached = _ask(src)
    assert where.startswith(str(src)) and not cached
