"""amblab.codegen: the controller of a loop as self-contained C99 (``amblab codegen``).

Every block kind writes its own C (:meth:`amblab.sim.blocks.Block.emit_c`), the same
computation as its numba step in the same order, so the double build replays the engine's
control to rounding. :func:`emit_program` emits any set of a program's pieces;
:mod:`amblab.codegen.controller` picks the controller side of a scenario's loop and writes
``amblab_controller.h/.c``, a replay harness, the trace of a run and a Makefile.
"""

from .program import CProgram, emit_program

__all__ = ["CProgram", "emit_program"]
