"""amblab.sim: the sampled-data engine (one compiled kernel for every method).

The independent python-control path lives in :mod:`amblab.sim.lti`.
"""

from .program import SPECIAL_SIGNALS, BlockSpec, LoopBuilder, Program, block_components
from .simulate import SimState, initial_state, simulate

__all__ = ["LoopBuilder", "Program", "BlockSpec", "SPECIAL_SIGNALS", "block_components",
           "simulate", "SimState", "initial_state"]
