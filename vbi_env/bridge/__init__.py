"""Bridge mode sources behind one interface (:class:`ModalBridge`).

``build_bridge`` dispatches on ``model``: ``beam`` (this package's Hermite
beam), ``plate`` (scikit-fem plate FE) and ``modal`` (imported nodal modes).
"""
from __future__ import annotations

import pathlib

from ..errors import ScenarioError
from .base import EFFECT_KINDS, Effect, ModalBridge  # noqa: F401


def check_bridge_config(cfg: dict, w=None) -> tuple[float, float] | None:
    """Check a merged ``[bridge]`` table without building the bridge (``w``: its
    :class:`~vbi_env.validation.Where`, for file lines).  Returns the deck
    ``(length_m, width_m)`` when the keys fix it (beam, plate), else None
    (modal data: known once its file is read)."""
    from ..validation import Where, choice

    w = w or Where("bridge")
    model = choice(w.at("model"), cfg.get("model", "beam"), ("beam", "plate", "modal"))
    if model == "beam":
        from .beam import parse_beam_config
        c = parse_beam_config(cfg, w)
        return c.length_m, c.width_m
    if model == "plate":
        from .plate import parse_plate_config
        geometry, _ = parse_plate_config(cfg, w)
        return geometry.length, geometry.width
    from .modal_io import parse_modal_config
    parse_modal_config(cfg, w)
    return None


def build_bridge(cfg: dict, base_dir=".") -> ModalBridge:
    """Build the bridge of a scenario's ``[bridge]`` table (file paths relative
    to ``base_dir``)."""
    base_dir = pathlib.Path(base_dir)
    model = cfg.get("model", "beam")
    if model == "beam":
        from .beam import build_beam_bridge
        return build_beam_bridge(cfg)
    if model == "plate":
        from .plate import build_plate_bridge
        return build_plate_bridge(cfg, base_dir)
    if model == "modal":
        from .modal_io import load_modal_bridge
        return load_modal_bridge(cfg, base_dir)
    raise ScenarioError(f"bridge.model = {model!r} must be 'beam', 'plate' or 'modal'")
