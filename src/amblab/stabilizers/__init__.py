"""Stabilizers: discrete PID, LQG with integral action (LQGi), MIMO assembly.

Every design returns a discrete ``control.StateSpace`` (or a dataclass holding one as
``controller``) from the error ``e = r - y`` to the control ``u``.
"""

from .lqgi import (
    MBC500_LQGI_WEIGHTS,
    LQGIDesign,
    LQGIWeights,
    closed_loop_spectral_radius,
    design_lqgi,
    design_mbc500_lqgi,
)
from .mimo import block_diagonal
from .pid import design_pid
from .pid_eq4 import design_pid_eq4

__all__ = [
    "design_pid",
    "design_pid_eq4",
    "design_lqgi",
    "design_mbc500_lqgi",
    "LQGIDesign",
    "LQGIWeights",
    "MBC500_LQGI_WEIGHTS",
    "closed_loop_spectral_radius",
    "block_diagonal",
]
