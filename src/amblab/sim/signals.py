"""Built-in signals of every loop: their names and their fixed places in the signal vector."""

from __future__ import annotations

__all__ = ["SIG_T", "SIG_SPEED", "SIG_THETA", "SIG_SPEED_MEAS", "SIG_THETA_MEAS", "N_SPECIAL",
           "SPECIAL_SIGNALS", "TWO_PI"]

import math

SIG_T = 0  # time t_k [s]
SIG_SPEED = 1  # true rotor speed [Hz] (speed-dependent plants)
SIG_THETA = 2  # true rotor angle [rad]
SIG_SPEED_MEAS = 3  # measured speed [Hz] (controller blocks)
SIG_THETA_MEAS = 4  # measured angle [rad] (controller blocks)
N_SPECIAL = 5

SPECIAL_SIGNALS = {
    "t_s": SIG_T,
    "speed_hz": SIG_SPEED,
    "theta_rad": SIG_THETA,
    "speed_meas_hz": SIG_SPEED_MEAS,
    "theta_meas_rad": SIG_THETA_MEAS,
}

TWO_PI = 2.0 * math.pi
