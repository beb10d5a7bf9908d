"""Where numba keeps the compiled kernels of :mod:`sracomp.spatial` and
:mod:`sracomp.compensation`: by content, not by path.

numba's own cache keys a kernel by its source file's path and modification time, and by that
file only: every new checkout or copy of the same sources compiled again (minutes on two
cores), and a changed ``solvers.py`` left ``step.py``'s cached pipeline, which calls it,
stale. Here, unless ``NUMBA_CACHE_DIR`` is set:

* the cache folder is ``$XDG_CACHE_HOME/sracomp/numba/<digest>`` (default ``~/.cache``), the
  digest a SHA-256 of every ``spatial/*.py`` and ``compensation/*.py`` source: any change
  starts afresh, any copy of the same sources finds what another compiled;
* :class:`SourceContentLocator` (given to numba through its ``CACHE_LOCATOR_CLASSES`` setting,
  unless ``NUMBA_CACHE_LOCATOR_CLASSES`` is set) puts this package's kernels in that folder
  under a name free of the checkout's path, and stamps their index with the file's SHA-256
  instead of its modification time (which a fresh clone resets).

numba still keys each kernel by its signature, numba version, Python version and CPU. A cache
folder that cannot be written leaves numba's own in-tree caching. Nothing here is maths: it
only tells numba where to look; importing it has that effect once.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba
from numba.core.caching import UserProvidedCacheLocator

#: The folders whose modules hold kernels (this package's and the control step's).
_HERE = Path(__file__).resolve().parent
KERNEL_FOLDERS = (_HERE, _HERE.parent / "compensation")


class SourceContentLocator(UserProvidedCacheLocator):
    """numba's user-folder locator for this package's kernels, keyed by their sources' content
    (see the module docstring); other files get numba's next locator."""

    @classmethod
    def from_function(cls, py_func: object, py_file: str) -> SourceContentLocator | None:
        if Path(py_file).resolve().parent not in KERNEL_FOLDERS:
            return None
        return super().from_function(py_func, py_file)

    @classmethod
    def get_suitable_cache_subpath(cls, py_file: str) -> str:
        return Path(py_file).resolve().parent.name

    def get_source_stamp(self) -> str:
        return hashlib.sha256(Path(self._py_file).read_bytes()).hexdigest()


def _configure() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    digest = hashlib.sha256()
    for folder in KERNEL_FOLDERS:
        for src in sorted(folder.glob("*.py")):
            digest.update(src.read_bytes())
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    folder = Path(base) / "sracomp" / "numba" / digest.hexdigest()[:16]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not os.access(folder, os.W_OK):
            return
    except OSError:
        return
    numba.config.CACHE_DIR = str(folder)
    if not os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES"):
        numba.config.CACHE_LOCATOR_CLASSES = ",".join((
            f"{__name__}.SourceContentLocator",
            "UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator",
            "IPythonCacheLocator", "ZipCacheLocator",
        ))  # fmt: skip


_configure()
