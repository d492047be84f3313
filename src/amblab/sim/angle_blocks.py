"""Names of the angular repetitive-controller block kept where plug-ins import them.

The block lives in :mod:`amblab.sim.blocks.angle_rc` (its validation ``angle_rc_data`` and the
codes of its gated outputs ``GATED``).
"""

from __future__ import annotations

from .blocks.angle_rc import GATED, angle_rc_data

__all__ = ["GATED", "angle_rc_data"]
