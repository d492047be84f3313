"""ISO 14839-3 evaluation zones of the peak sensitivity of an AMB control loop.

ISO 14839-3 grades a bearing loop by the peak of its sensitivity function ``|S| = |1/(1+L)|``:
zone A (newly commissioned machines) below 3 (9.5 dB), B (unrestricted long-term operation)
3 to 4 (12 dB), C (restricted operation) 4 to 5 (14 dB), D (damage may occur) above 5.
The boundaries are kept as plain values so a project can use its own.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigError
from .spectrum import to_db

__all__ = ["ISO_ZONE_BOUNDARIES", "iso_zone", "db"]

#: Peak |S| [-] at the A/B, B/C and C/D zone boundaries of ISO 14839-3
#: (20 log10: 9.54, 12.04, 13.98 dB, quoted in the standard as 9.5, 12 and 14 dB).
ISO_ZONE_BOUNDARIES: tuple[float, float, float] = (3.0, 4.0, 5.0)

_ZONES = ("A", "B", "C", "D")


def _check_boundaries(boundaries: Sequence[float]) -> tuple[float, float, float]:
    try:
        b = tuple(float(v) for v in boundaries)
    except (TypeError, ValueError):
        raise ConfigError("boundaries", boundaries,
                          "three increasing positive peak |S| values [-]") from None
    if len(b) != 3 or not all(np.isfinite(v) and v > 0 for v in b) or not b[0] < b[1] < b[2]:
        raise ConfigError("boundaries", boundaries,
                          "three increasing positive peak |S| values [-], e.g. (3.0, 4.0, 5.0)")
    return b  # type: ignore[return-value]


def iso_zone(peak_s: float, boundaries: Sequence[float] = ISO_ZONE_BOUNDARIES) -> str:
    """ISO 14839-3 zone of a peak sensitivity.

    ``"A"`` if ``peak_s < b0``, ``"B"`` if ``b0 <= peak_s < b1``, ``"C"`` if
    ``b1 <= peak_s < b2``, ``"D"`` if ``peak_s >= b2`` (a boundary value belongs to the worse
    zone; ``inf``, a loop on the stability boundary, is zone D).

    Parameters
    ----------
    peak_s : float
        Peak of ``|S|`` over frequency, absolute [-] (not dB), >= 0.
    boundaries : sequence of 3 float
        Increasing positive A/B, B/C, C/D boundaries [-]; default :data:`ISO_ZONE_BOUNDARIES`.

    Returns
    -------
    str
        ``"A"``, ``"B"``, ``"C"`` or ``"D"``.

    Examples
    --------
    >>> iso_zone(2.5), iso_zone(3.0), iso_zone(4.5), iso_zone(10 ** (14.5 / 20))
    ('A', 'B', 'C', 'D')
    >>> iso_zone(2.5, boundaries=(2.0, 2.2, 2.4))
    'D'
    """
    b = _check_boundaries(boundaries)
    try:
        p = float(peak_s)
    except (TypeError, ValueError):
        raise ConfigError("peak_s", peak_s, "a peak |S| >= 0 [-]") from None
    if np.isnan(p) or p < 0:
        raise ConfigError("peak_s", peak_s, "a peak |S| >= 0 [-]")
    return _ZONES[int(np.searchsorted(b, p, side="right"))]


def db(x: ArrayLike) -> float | np.ndarray:
    """Magnitude in decibels, ``20 log10(|x|)`` (floor -300 dB, see ``to_db``).

    Parameters
    ----------
    x : array_like
        Magnitude(s), e.g. a peak |S| [-].

    Returns
    -------
    float or numpy.ndarray
        Level [dB]; a float for scalar input.

    Examples
    --------
    >>> [round(db(b), 2) for b in ISO_ZONE_BOUNDARIES]
    [9.54, 12.04, 13.98]
    """
    return to_db(x)
