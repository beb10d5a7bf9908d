"""The compiled kernels' cache is keyed by the sources' content: a copy of the same sources at
another path (a fresh clone, another venv) finds what was compiled; a changed source — even
one the step only calls, such as solvers.py or body/measured.py — does not."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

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


@pytest.mark.parametrize("changed", ["compensation/solvers.py", "body/measured.py"])
def test_a_copy_of_the_sources_elsewhere_finds_the_compiled_kernels(tmp_path, changed):
    """... and a change to a module holding kernels the step calls — the solvers, the
    measured body's (another folder than the step's) — is a miss."""
    if os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("NUMBA_DISABLE_JIT") == "1":
        pytest.skip("numba's cache folder is set by the environment")
    warm_kernels(ArmModel.builtin("gen3lite"), lambda _text: None)  # compiled here, if not yet
    src = tmp_path / "clone" / "src"
    shutil.copytree(Path(sracomp.__file__).parent, src / "sracomp",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    for f in (src / "sracomp" / "compensation").glob("*.py"):
        os.utime(f, (1e9, 1e9))  # another modification time, as a fresh clone has
    where, cached = _ask(src)
    assert where.startswith(str(src)) and cached
    with (src / "sracomp" / changed).open("a") as f:
        f.write("\n# a change to a kernel the step calls\n")
    where, cached = _ask(src)
    assert where.startswith(str(src)) and not cached


def _cache_folder(name: str) -> Path:
    """A fresh folder inside the kernel cache folder (where the safe cache file applies)."""
    import numba

    if not numba.config.CACHE_DIR:
        pytest.skip("no writable kernel cache folder: numba caches in-tree")
    folder = Path(numba.config.CACHE_DIR) / f"{name}-{os.getpid()}"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _cache_files(tmp: Path):
    """Two processes' views (two cache-file objects) of one kernel's index in the cache."""

    from sracomp.spatial.kernel_cache import SignatureSafeCacheFile

    return [SignatureSafeCacheFile(str(tmp), "k-1.py311", "stamp") for _ in range(2)]


def _key_and_data(n: int) -> tuple[tuple, tuple]:
    """A cache key and a compiled entry of the shape numba gives them, for a kernel taking the
    control step's scratch record of an ``n``-joint arm (the records differ only in shapes)."""
    import numba
    from numba.core.typing import signature

    from sracomp.compensation import state

    args = (numba.typeof(state.work(n)[0]),)
    return (args, ("cpu", "generic"), ("bytecode", "cells")), (
        f"code for {n}", None, None, signature(numba.types.int64, *args), False)  # fmt: skip


def test_two_signatures_saved_at_once_never_share_a_file(tmp_path):
    """numba numbers a new entry by the index it read: two processes saving two signatures at
    once took the same number, and one signature's code was loaded for the other's."""
    folder = _cache_folder("test")
    try:
        first, second = _cache_files(folder)
        (k6, d6), (k7, d7) = _key_and_data(6), _key_and_data(7)
        stale = second._load_index()  # both read the index before either wrote it
        second._load_index = lambda: dict(stale)
        late = []  # the first process's data file is written last
        first._save_data = lambda name, data: late.append((name, data))
        first.save(k6, d6)
        second.save(k7, d7)  # writes the index it read, without the 6-joint entry
        del second._load_index, first._save_data
        for name, data in late:
            first._save_data(name, data)
        assert first.load(k7)[0] == "code for 7"
        assert first.load(k6) in (None, d6)  # lost at worst (compiled again), never crossed
        first.save(k6, d6)
        assert first.load(k6)[0] == "code for 6" and first.load(k7)[0] == "code for 7"
    finally:
        shutil.rmtree(folder)


def test_an_entry_holding_another_signatures_code_is_not_loaded(tmp_path):
    """A cache written by an older version may hold such a crossed entry: it is a miss."""
    folder = _cache_folder("crossed")
    try:
        cache, _ = _cache_files(folder)
        (k6, _d6), (_k7, d7) = _key_and_data(6), _key_and_data(7)
        cache._save_data("crossed.nbc", d7)
        cache._save_index({k6: "crossed.nbc"})
        assert cache.load(k6) is None
        cache._save_index({k6: "crossed.nbc", _k7: "crossed.nbc"})
        assert cache.load(_k7)[0] == "code for 7"
    finally:
        shutil.rmtree(folder)


RACE = """
import sys, numpy as np
import sracomp.spatial.kernel_cache  # noqa: F401  (installs the cache file)
from numba import njit

@njit(cache=True)
def total(rec):
    return rec["a"].shape[0] * 1000 + rec["b"].shape[0]

out = []
for n in map(int, sys.argv[1].split(",")):
    rec = np.zeros(1, dtype=[("a", "f8", (n,)), ("b", "f8", (2 * n,))])[0]
    out.append(total(rec) == n * 1000 + 2 * n)
print(all(out))
"""


def test_processes_compiling_one_kernel_at_once_each_get_their_own_code(tmp_path):
    """End to end: two processes compile six signatures each of one cached kernel into an
    empty cache at the same moment; a third loads all twelve and each computes its own
    answer (with numba's own naming, interleaved saves crossed entries)."""
    script = tmp_path / "race_kernel.py"
    script.write_text(RACE)
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
    env.update(NUMBA_CACHE_DIR=str(tmp_path / "nb"), PYTHONPATH=os.pathsep.join(
        [str(Path(sracomp.__file__).parents[1]), env.get("PYTHONPATH", "")]))  # fmt: skip
    sets = ["3,5,7,9,11,13", "4,6,8,10,12,14"]
    runs = [subprocess.Popen([sys.executable, str(script), s], env=env, stdout=subprocess.PIPE,
                             text=True) for s in sets]  # fmt: skip
    assert all(r.communicate(timeout=300)[0].split() == ["True"] for r in runs)
    check = subprocess.run([sys.executable, str(script), ",".join(sets)], env=env,
                           capture_output=True, text=True, timeout=300, check=True)  # fmt: skip
    assert check.stdout.split() == ["True"]
