"""Plug-in controllers: added to the error at the input of the stabilizer, ``u = C1(e + w)``.

A plug-in type is registered in :data:`PLUGINS` as
``fn(builder, table, field, ctx) -> name of its raw output signal``: it adds its blocks to the
:class:`~amblab.sim.program.LoopBuilder` (reading the error signal ``ctx.error``) and the
runner gates the output on at the table's ``on_s`` and adds it at the injection point
(``inject = "error"``, the default: to the error at the input of C1; ``"control"``: to the
control after C1). ``table`` holds the plug-in's own keys (the runner strips
:data:`COMMON_PLUGIN_KEYS`); ``ctx`` is a :class:`PluginContext`.
"""

from collections.abc import Callable

from . import resonator_tables  # noqa: F401  (registers the table bending_band_rms)
from .angular_rc import angular_rc_plugin
from .context import COMMON_PLUGIN_KEYS, INJECT_POINTS, PluginContext
from .lti import lti_plugin
from .resonator_plugin import resonator_plugin
from .time_rc import time_rc_plugin
from .xu2017 import xu_gnf_plugin, xu_rc_plugin
from .xu2017_analysis import xu_rc_table  # noqa: F401  (registers the post-run table)

__all__ = ["PLUGINS", "PluginContext", "COMMON_PLUGIN_KEYS", "INJECT_POINTS", "lti_plugin",
           "angular_rc_plugin", "time_rc_plugin", "resonator_plugin"]

#: plug-in type -> builder function (see the module docstring)
PLUGINS: dict[str, Callable] = {"lti": lti_plugin, "resonator": resonator_plugin,
                                "xu_gnf": xu_gnf_plugin, "xu_rc": xu_rc_plugin,
                                "angular_rc": angular_rc_plugin, "time_rc": time_rc_plugin}
