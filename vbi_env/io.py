"""Atomic file writes and strict JSON: the helpers every writer of result and
cache files uses.

A reader never sees a half-written file: the data go to a temporary file in
the target's folder, which then replaces the target in one ``os.replace``
(atomic on POSIX and Windows for files on the same file system).
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import pathlib
import tempfile

__all__ = ["atomic_open", "atomic_write_text", "jsonable", "strict_json"]


@contextlib.contextmanager
def atomic_open(path, mode: str = "w", encoding: str | None = "utf-8"):
    """Open a temporary file next to ``path``; on a clean exit it replaces ``path``.

    Parameters
    ----------
    path : str or pathlib.Path
        Target file; its folder is created if missing.
    mode : {"w", "wb"}
        Text or binary.
    encoding : str or None
        Text encoding (ignored for ``"wb"``).

    Yields
    ------
    file object
        Write to it; on an exception the temporary file is removed and
        ``path`` is left as it was.
    """
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode, encoding=None if "b" in mode else encoding) as f:
            yield f
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> pathlib.Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_open(path, "w") as f:
        f.write(text)
    return pathlib.Path(path)


def jsonable(obj):
    """``obj`` with numpy arrays and scalars as Python values and non-finite
    floats as ``None``, so it serialises as strict JSON (RFC 8259 has no
    NaN or Infinity; ``json.dumps`` would write ``-Infinity``)."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def strict_json(obj, **kw) -> str:
    """``json.dumps`` of :func:`jsonable` ``(obj)``: non-finite numbers become ``null``."""
    return json.dumps(jsonable(obj), allow_nan=False, **kw)
