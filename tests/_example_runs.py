"""The shipped examples whose run several test modules check: the CLI example test
(tests/test_cli.py) and the module of the example's paper. The suite runs each once, through
``amblab run --example`` (the ``example_run`` fixture in conftest.py); the other examples are
run by the CLI test alone."""

from __future__ import annotations

SHARED_EXAMPLES = ("xu-2017", "okada-turn-on", "okada-speeds", "okada-ramp",
                   "kang-tsao-2016-constant", "kang-tsao-2016-varying", "ross-amb-rotor")
SHARED_EXAMPLES += ("commissioning-rig", "commissioning", "balancing-rotor")  # issue 23
SHARED_EXAMPLES += ("ross-design-review",)  # issue 20: tests/test_unbalance_response.py
SHARED_EXAMPLES += ("rotor-drop",)  # issue 25: tests/test_contact_scenario.py
SHARED_EXAMPLES += ("ross-rotor-drop",)  # issue 25 (ROSS): tests/test_ross_drop.py
