"""Plug-in controllers: added to the error at the input of the stabilizer, ``u = C1(e + w)``.

A plug-in type is registered in :data:`PLUGINS` as
``fn(builder, table, field, plant, dt, index) -> name of its raw output signal``: it adds its
blocks to the :class:`~amblab.sim.program.LoopBuilder` (reading the error signal ``"e"``) and
the runner gates the output on at the table's ``on_s`` and adds it to the error. The method
issues register theirs here.
"""

from collections.abc import Callable

from .lti import lti_plugin
from .resonator_plugin import resonator_plugin

__all__ = ["PLUGINS", "lti_plugin", "resonator_plugin"]

#: plug-in type -> builder function (see the module docstring)
PLUGINS: dict[str, Callable] = {"lti": lti_plugin, "resonator": resonator_plugin}
