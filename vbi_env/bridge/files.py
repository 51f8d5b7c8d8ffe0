"""Bridge files: the one reader that merges a ``file = ...`` bridge TOML under
the inline ``[bridge]`` keys (scenarios, ``vbi modes`` and the plate builder use it)."""
from __future__ import annotations

import pathlib

from ..errors import ScenarioError
from ..tomlio import read_toml

__all__ = ["DATA_DIR", "resolve_data_file", "merge_bridge_file"]

#: The package's data folder (``bridges/``, ``vehicles/``).
DATA_DIR = pathlib.Path(__file__).resolve().parent.parent / "data"


def resolve_data_file(name: str, base_dir) -> pathlib.Path:
    """A ``file = ...`` path: relative to ``base_dir``, else to the package's
    ``vbi_env/data`` folder (so ``"bridges/asvej.toml"`` always resolves)."""
    for root in (pathlib.Path(base_dir), DATA_DIR):
        candidate = (root / name).expanduser()
        if candidate.exists():
            return candidate
    raise ScenarioError(f"bridge.file = {name!r} not found (relative to {base_dir} or {DATA_DIR})")


def key_line(text: str, key: str) -> int | None:
    """1-based line of the first ``key =`` in TOML ``text``, or None."""
    for no, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if stripped.startswith(f"{key} ") or stripped.startswith(f"{key}="):
            return no
    return None


def merge_bridge_file(cfg: dict, base_dir, allowed: set | None = None) -> dict:
    """``cfg`` with the keys of its ``file`` TOML merged in (inline keys win).

    Parameters
    ----------
    cfg : dict
        A ``[bridge]`` table.  Without ``file``, or for ``model = "modal"``
        (whose ``file`` is its modal data), a copy of it is returned.
    base_dir : path
        Folder the ``file`` path is relative to (else the package data folder).
    allowed : set or None
        Keys the file may hold; any other raises :class:`ScenarioError`
        naming the file and the line.

    Notes
    -----
    The file holds the bridge keys at top level (columns as ``[[columns]]``)
    or inside a ``[bridge]`` table.
    """
    if "file" not in cfg or cfg.get("model") == "modal":
        return dict(cfg)
    path = resolve_data_file(str(cfg["file"]), base_dir)
    data, text = read_toml(path, "bridge.file")
    if isinstance(data.get("bridge"), dict):          # keys given as a [bridge] table
        data = data["bridge"]
    for key in data if allowed is not None else ():
        if key not in allowed:
            line = key_line(text, key)
            raise ScenarioError(f"unknown bridge key {key!r} ({path}{'' if line is None else f':{line}'})")
    return {**data, **{k: v for k, v in cfg.items() if k != "file"}}
