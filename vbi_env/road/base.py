"""The road-profile interface (model-spec section 3).

A profile gives the height ``r`` (m, up positive) and its exact slope
``dr/dx`` for two wheel tracks: track 0 is the track at the smaller ``y``
("left" in CSV files), track 1 the one at the larger ``y``.  ``x`` is in the
bridge frame (m) and may be negative (approach of direction +1 traffic) or
beyond the deck length (approach of direction -1 traffic).
"""
from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class RoadProfile(ABC):
    """Two-track road profile.

    Attributes
    ----------
    x_range_m : tuple (x_min, x_max) or None
        Where the profile is defined; None means everywhere.
    """

    x_range_m: tuple | None = None

    @abstractmethod
    def height(self, x_m, track) -> np.ndarray:
        """Road height r (m, up) at ``x_m`` on ``track`` (0 or 1), broadcast."""

    @abstractmethod
    def slope(self, x_m, track) -> np.ndarray:
        """Exact ``dr/dx`` (dimensionless) at ``x_m`` on ``track``, broadcast."""
