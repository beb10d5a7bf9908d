"""Where numba keeps the compiled kernels of :mod:`sracomp.spatial`, :mod:`sracomp.body` and
:mod:`sracomp.compensation`: by content, not by path.

numba's own cache keys a kernel by its source file's path and modification time, and by that
file only: every new checkout or copy of the same sources compiled again (minutes on two
cores), and a changed ``solvers.py`` left ``step.py``'s cached pipeline, which calls it,
stale. Here, unless ``NUMBA_CACHE_DIR`` is set:

* the cache folder is ``$XDG_CACHE_HOME/sracomp/numba/<digest>`` (default ``~/.cache``), the
  digest a SHA-256 of every ``spatial/*.py``, ``body/*.py`` and ``compensation/*.py`` source:
  any change starts afresh (a kernel is compiled with the kernels it calls, which may live in
  another of these folders), any copy of the same sources finds what another compiled;
* :class:`SourceContentLocator` (given to numba through its ``CACHE_LOCATOR_CLASSES`` setting,
  unless ``NUMBA_CACHE_LOCATOR_CLASSES`` is set) puts this package's kernels in that folder
  under a name free of the checkout's path, and stamps their index with the file's SHA-256
  instead of its modification time (which a fresh clone resets).

* :class:`SignatureSafeCacheFile` stores each compiled signature in a file named after that
  signature, under a lock, and refuses a file whose signature is not the one asked for. numba
  names a new entry by the number of entries its index holds when it reads it: two processes
  compiling two signatures of one kernel at once (``pytest -n 2`` on an empty cache) both took
  number k, the index ended mapping one signature to the other's machine code, and every later
  run loaded it — ``box_qp`` of a 6-joint scratch record ran with a 7-joint one's field
  offsets and returned its start point (seen once in CI; one such entry was also found in an
  older cache here). For an arm's command this is not an acceptable cache miss.

numba still keys each kernel by its signature, numba version, Python version and CPU. A cache
folder that cannot be written leaves numba's own in-tree caching. Nothing here is maths: it
only tells numba where to look; importing it has that effect once.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from collections.abc import Iterator
from pathlib import Path

import numba
from numba.core import caching
from numba.core.caching import IndexDataCacheFile, UserProvidedCacheLocator

try:  # POSIX; elsewhere the names alone keep signatures apart (an index entry may be lost)
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

#: The folders whose modules hold kernels (this package's, the body model's and the control
#: step's).
_HERE = Path(__file__).resolve().parent
KERNEL_FOLDERS = (_HERE, _HERE.parent / "body", _HERE.parent / "compensation")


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


class SignatureSafeCacheFile(IndexDataCacheFile):
    """numba's index-and-data cache file, safe when processes compile one kernel at once (see
    the module docstring), for the kernels numba keeps in its cache folder (this package's,
    or ``NUMBA_CACHE_DIR``) or beside this package's sources; elsewhere numba's own."""

    def __init__(self, cache_path: str, filename_base: str, source_stamp: object) -> None:
        super().__init__(cache_path, filename_base, source_stamp)
        where = Path(cache_path).resolve()
        numba_dir = numba.config.CACHE_DIR
        roots = [*KERNEL_FOLDERS] + ([Path(numba_dir)] if numba_dir else [])
        self._ours = any(where.is_relative_to(root.resolve()) for root in roots)

    @contextlib.contextmanager
    def _locked(self) -> Iterator[None]:
        if fcntl is None:
            yield
            return
        with open(self._index_path + ".lock", "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    def save(self, key: tuple, data: tuple) -> None:
        """The entry's file named by a digest of its key; the index read, changed and written
        under an exclusive lock, the data written before the index points at it."""
        if not self._ours:
            super().save(key, data)
            return
        name = self._data_name(int(hashlib.sha256(repr(key).encode()).hexdigest()[:15], 16))
        self._save_data(name, data)  # numba writes it to a temporary file, then renames it
        with self._locked():
            overloads = self._load_index()
            if overloads.get(key) != name:
                overloads[key] = name
                self._save_index(overloads)

    def load(self, key: tuple) -> tuple | None:
        """The entry for ``key``, or None (compile afresh) when its file holds another
        signature's code."""
        data = super().load(key)
        if data is None or not self._ours:
            return data
        return data if _signature_of(data) in (None, tuple(key[0])) else None


def _signature_of(data: tuple) -> tuple | None:
    """The argument types a compiled entry was built for (numba's ``CompileResult._reduce``
    puts its signature fourth), or None for an entry of another shape."""
    sig = data[3] if isinstance(data, tuple) and len(data) > 3 else None
    args = getattr(sig, "args", None)
    return tuple(args) if args is not None else None


def _configure() -> None:
    caching.IndexDataCacheFile = SignatureSafeCacheFile  # the name numba's Cache builds its file by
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
