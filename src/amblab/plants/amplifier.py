"""Power amplifier model: a first-order low-pass from command [V] to coil current [A].

Xu, Chen & Liu (2017) Eq. 4: ``G_w(s) = k_w omega_w / (s + omega_w)`` (voltage-sourced
amplifier with current feedback, simplified to its dominant pole).
"""

from __future__ import annotations

import math

import control
import numpy as np

from ..errors import ConfigError

__all__ = ["amplifier_matrices", "amplifier_tf"]


def _check(k_w: float, omega_w_rad_s: float) -> tuple[float, float]:
    for name, v in (("k_w_a_per_v", k_w), ("omega_w_rad_s", omega_w_rad_s)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
            raise ConfigError(name, v, "a finite number > 0")
    return float(k_w), float(omega_w_rad_s)


def amplifier_matrices(k_w: float, omega_w_rad_s: float, n: int = 1
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of ``n`` identical amplifiers ``i' = -omega_w i + k_w omega_w v``.

    Parameters
    ----------
    k_w : float
        DC gain [A/V].
    omega_w_rad_s : float
        Bandwidth (pole) [rad/s].
    n : int
        Number of channels.

    Returns
    -------
    a, b : ndarray, shape (n, n)
    """
    k_w, w = _check(k_w, omega_w_rad_s)
    return -w * np.eye(n), k_w * w * np.eye(n)


def amplifier_tf(k_w: float, omega_w_rad_s: float) -> control.TransferFunction:
    """``G_w(s)`` as a continuous python-control transfer function.

    Examples
    --------
    >>> g = amplifier_tf(1.23e-4, 1683.0)
    >>> round(float(abs(g(0.0))), 8)
    0.000123
    """
    k_w, w = _check(k_w, omega_w_rad_s)
    return control.tf([k_w * w], [1.0, w])
