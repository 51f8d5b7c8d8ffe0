"""The one home of vbi_env's disk caches (``$VBI_CACHE_DIR``, default ``~/.cache/vbi_env``).

Each bridge source that solves an eigenproblem keeps its results in a
sub-folder (``plate/``, ``beam/``) as one ``.npz`` file per geometry, named by
the sha256 of a JSON description of everything that determines the content
(:func:`content_key`).  Files are written atomically (:mod:`vbi_env.io`);
a missing, corrupt or unreadable file reads as a miss, and a failed write
only warns: the cache can always be deleted.

In memory, :func:`memory_store` holds the process-wide caches (the built
bridges with their sampled tables, :func:`vbi_env.search.space.get_bridge`).
"""
from __future__ import annotations

import hashlib
import json
import os
import pathlib
import shutil
import sys
import warnings
import zipfile

import numpy as np

from .io import atomic_open

__all__ = ["cache_root", "cache_file", "content_key", "read_arrays", "write_arrays", "memory_store"]


def cache_root() -> pathlib.Path:
    """``$VBI_CACHE_DIR`` or ``~/.cache/vbi_env``."""
    return pathlib.Path(os.environ.get("VBI_CACHE_DIR") or "~/.cache/vbi_env").expanduser()


def content_key(payload: dict) -> str:
    """sha256 (hex) of ``payload`` as canonical JSON (sorted keys, floats as JSON numbers)."""
    text = json.dumps(payload, sort_keys=True, default=float)
    return hashlib.sha256(text.encode()).hexdigest()


def cache_file(kind: str, payload: dict) -> pathlib.Path:
    """``cache_root() / kind / <content_key(payload)>.npz``."""
    return cache_root() / kind / f"{content_key(payload)}.npz"


def read_arrays(path: pathlib.Path) -> dict | None:
    """All arrays of the ``.npz`` file ``path``, or None when it is missing or unreadable."""
    try:
        with np.load(path) as z:
            return {name: z[name] for name in z.files}
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None


def write_arrays(path: pathlib.Path, arrays: dict) -> None:
    """Write ``arrays`` to ``path`` (``.npz``) atomically; a failure only warns."""
    try:
        with atomic_open(path, "wb") as f:
            np.savez(f, **arrays)
    except OSError as exc:
        warnings.warn(f"cache not written to {path}: {exc}")


_MEMORY: dict[str, dict] = {}


def memory_store(name: str) -> dict:
    """The process-wide in-memory cache called ``name`` (a plain dict, created
    on first use), e.g. ``"bridges"``: built bridges shared by the searches and
    the environments of one process."""
    return _MEMORY.setdefault(name, {})


class BoundedStore(dict):
    """A dict that keeps only its ``max_items`` most recently used entries
    (for caches of large objects, e.g. sampled roads in a Monte Carlo study
    where every run draws its own road)."""

    def __init__(self, max_items: int):
        super().__init__()
        self.max_items = int(max_items)

    def __getitem__(self, key):
        value = super().pop(key)
        super().__setitem__(key, value)          # most recent last
        return value

    def __setitem__(self, key, value):
        if key in self:
            super().pop(key)
        super().__setitem__(key, value)
        while len(self) > self.max_items:
            super().pop(next(iter(self)))


def bounded_store(name: str, max_items: int) -> BoundedStore:
    """The process-wide :class:`BoundedStore` called ``name``."""
    store = _MEMORY.get(name)
    if not isinstance(store, BoundedStore):
        store = _MEMORY[name] = BoundedStore(max_items)
    return store


#: Built bridges kept per process (each with its sampled tables).
BRIDGE_CACHE_SIZE = 16
#: Assembled multibody vehicles kept per process (a data file with its parameter overrides).
VEHICLE_CACHE_SIZE = 64


def vehicle_store() -> BoundedStore:
    """The process-wide store of assembled vehicles, keyed by the data file
    (path, modification time, size) and the parameter overrides: a search or
    a sweep reads and assembles each vehicle once."""
    return bounded_store("vehicles", VEHICLE_CACHE_SIZE)


def bridge_store() -> BoundedStore:
    """The process-wide store of built bridges, keyed by
    :func:`vbi_env.simulation.bridge_cache_key`: a built bridge also keeps its
    sampled tables, so every later crossing on it reuses them."""
    return bounded_store("bridges", BRIDGE_CACHE_SIZE)


# ------------------------------------------------------------ numba's cache
#: How many numba cache folders (one per state of the compiled sources) to keep.
NUMBA_CACHES_KEPT = 3


def compiled_sources_key(package_dir: pathlib.Path | None = None) -> str:
    """sha256 (16 hex digits) of every package module that numba compiles.

    Numba keys its on-disk cache by each function's own file, not by the
    functions it inlines from other modules: after an edit or upgrade of
    ``coupling/kernels.py``, a cached caller in ``solver/`` would run stale
    machine code.  Keying the whole cache folder by all compiled sources at
    once rules that out."""
    root = pathlib.Path(package_dir or pathlib.Path(__file__).resolve().parent)
    digest = hashlib.sha256()
    marker = b"nb." + b"njit"              # (spelt in two so this file does not match itself)
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if marker in text:
            digest.update(str(path.relative_to(root)).encode() + b"\0" + text)
    return digest.hexdigest()[:16]


def _stamped_sources_key(base: pathlib.Path) -> str:
    """:func:`compiled_sources_key` of the installed package, read back from
    ``base/sources.json`` while no module's size or modification time (ns)
    has changed - the test numba applies to its own cached functions; reading
    and hashing every module costs each process about 7 ms, listing them 1-2 ms."""
    root = pathlib.Path(__file__).resolve().parent
    try:
        stamps = [[str(p.relative_to(root)), st.st_mtime_ns, st.st_size]
                  for p in sorted(root.rglob("*.py")) for st in (p.stat(),)]
    except OSError:
        return compiled_sources_key(root)
    stamp = hashlib.sha256(json.dumps([str(root), stamps]).encode()).hexdigest()
    memo = base / "sources.json"
    try:
        known = json.loads(memo.read_text())
    except (OSError, ValueError):
        known = {}
    if not isinstance(known, dict):
        known = {}
    key = known.get(stamp)
    if isinstance(key, str):
        return key
    key = compiled_sources_key(root)
    try:
        base.mkdir(parents=True, exist_ok=True)
        with atomic_open(memo, "w") as f:
            f.write(json.dumps({stamp: key}))
    except OSError:
        pass
    return key


def configure_numba_cache() -> pathlib.Path | None:
    """Point numba's cache at ``$VBI_CACHE_DIR/numba/<compiled_sources_key>``
    (unless the user set ``NUMBA_CACHE_DIR``), pruning all but the newest
    :data:`NUMBA_CACHES_KEPT` folders.  Call before any jitted module is
    imported; returns the folder (None when the user's setting stands or the
    folder cannot be made).

    numba itself is not imported here (``import vbi_env`` stays light): when
    it is not loaded yet, the folder is set through ``NUMBA_CACHE_DIR``, which
    numba reads when it loads (worker processes inherit it)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    base = cache_root() / "numba"
    folder = base / _stamped_sources_key(base)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        os.utime(folder)
        old = sorted((p for p in base.iterdir() if p.is_dir() and p != folder), key=lambda p: p.stat().st_mtime)
        for stale in old[: max(len(old) - (NUMBA_CACHES_KEPT - 1), 0)]:
            shutil.rmtree(stale, ignore_errors=True)
    except OSError:
        return None
    if "numba" in sys.modules:
        sys.modules["numba"].config.CACHE_DIR = str(folder)
    else:
        os.environ["NUMBA_CACHE_DIR"] = str(folder)
    return folder
