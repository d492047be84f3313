"""``[limits] touchdown = "contact"``: the plant's linear path replaced by the nonlinear rotor,
and the ``[[event]]`` faults (issue 25).

With ``touchdown = "contact"`` the runner builds, in place of the plant block ``P``::

    u (or u_amp) [V] -> i_ref = K u [A] -> i_cmd = gate(i_ref + i_ff) -> nl_rotor([i_cmd,
    power]) -> rotor (20 outputs) -> y_p = S rotor[0:8] (sensors k_s x(z_s), coil currents)

(:func:`amblab.plants.drop.contact_model`: ``K`` the amplifiers' DC gain, ``i_ff`` the
weight's current, ``S`` the rigid body's sensor map; ``controller_off`` switches ``i_cmd``
off, ``power_loss`` the exogenous ``power``), and taps the drop signals off the block's
outputs (:data:`DROP_SIGNALS`: contact force, penetration, friction power, race and spin
speed, coil currents, dissipated energy, the RK4 error estimate), recorded by default under
their names with SI units. The plant's unbalance forces (``[[disturbance]] type =
"unbalance"``, ``kind = "force"`` on its generalized forces) become the block's plane
unbalances (the spin may be free: the force follows the rotor's own speed); other input
disturbances have no path into the block and are refused.

Events in any loop: ``sensor_lost`` gates the measured channel (``ym``) off at ``t_s``,
``controller_off`` the plant's control input (or ``i_cmd``). The certificate and the
stability report are of the loop before the faults (the fault gates held on: the healthy
machine, :func:`healthy_program`) and, with the nonlinear rotor, of its linearization.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ScenarioError
from ..plants.drop import ContactModel, contact_model
from ..sim.blocks import flex_rotor as flex
from ..sim.blocks.nl_rotor import OUTPUT_UNITS
from ..sim.frozen import PLANT_ENTRY

__all__ = ["ContactPlan", "contact_plan", "add_contact_plant", "add_sensor_faults",
           "controller_off_s", "healthy_program", "DROP_SIGNALS", "FLEX_DROP_SIGNALS",
           "FAULT_GATE"]

#: recorded drop signals: name -> (first, last + 1 output of nl_rotor, channel names)
DROP_SIGNALS = {
    "plane_displacement": (0, 4, ["x_a", "y_a", "x_b", "y_b"]),
    "coil_current": (4, 8, ["i_ax", "i_ay", "i_bx", "i_by"]),
    "contact_force": (8, 10, ["A", "B"]),
    "penetration": (10, 12, ["A", "B"]),
    "friction_power": (12, 14, ["A", "B"]),
    "race_speed": (14, 16, ["A", "B"]),
    "spin_speed": (16, 17, ["spin"]),
    "dissipated_energy": (17, 19, ["A", "B"]),
    "integration_error": (19, 20, ["err"]),
}
#: the same signals off a ROSS rotor's flex_rotor (two planes A, B): name -> (first, last +
#: 1 output of flex_rotor, channel names)
FLEX_DROP_SIGNALS = {
    name: (*flex.output_spans(2)[name], ch) for name, (_, _, ch) in DROP_SIGNALS.items()}
#: name prefix of the event gates (held on in the healthy program)
FAULT_GATE = "fault:"


@dataclass
class ContactPlan:
    """What the runner needs to build a contact loop."""

    model: ContactModel
    disturbances: list
    exo: dict = field(default_factory=dict)   # name -> (width, fn(t_s) -> (n, width))
    substeps: int = 10
    kind: str = "nl_rotor"   # or "flex_rotor" (a ROSS plant: plants.flex_drop)

    @property
    def signals(self) -> dict:
        """Drop signal -> (first, last + 1 output of the rotor block, channel names)."""
        return FLEX_DROP_SIGNALS if self.kind == "flex_rotor" else DROP_SIGNALS

    def channels(self) -> dict:
        """Drop signal -> (channel names, units)."""
        units = flex.output_units(2) if self.kind == "flex_rotor" else OUTPUT_UNITS
        return {name: (list(ch), list(units[a:b]))
                for name, (a, b, ch) in self.signals.items()}


def _unbalance(scn, plant, rot_z: tuple[float, float]) -> tuple[tuple[complex, complex], list]:
    """Plane unbalances [kg m] (complex, phase at spin angle 0) from the scenario's unbalance
    forces on the generalized forces; the disturbances left for the inputs (None in place
    of those taken, so the indices stay the scenario's)."""
    za, zb = rot_z
    ua, ub = 0j, 0j
    keep = []
    for i, d in enumerate(scn.disturbances):
        if d.where != "input" and not (d.type == "unbalance" and d.kind == "force"):
            keep.append(d)
            continue
        ch = tuple(d.channels)
        if d.type != "unbalance" or d.kind != "force" or ch not in (("Fx", "Fy"),
                                                                    ("Pbeta", "mPalpha")):
            raise ScenarioError(f"disturbance[{i}]", d.type,
                                "with touchdown = 'contact': sensor disturbances, unbalance "
                                "runouts and unbalance forces on [Fx, Fy] or [Pbeta, "
                                "mPalpha] (the nonlinear rotor has no other input for "
                                "forces or amplifier noise)")
        h = d.harmonic
        if h.whirl != "forward" or h.order != 1:
            raise ScenarioError(f"disturbance[{i}].whirl", h.whirl,
                                "a forward 1x unbalance with touchdown = 'contact'")
        keep.append(None)
        s = h.amplitude * complex(math.cos(h.phase_rad), math.sin(h.phase_rad))
        if ch == ("Fx", "Fy"):   # static: F_a + F_b = F, z_a F_a + z_b F_b = 0
            ua += -zb * s / (za - zb)
            ub += za * s / (za - zb)
        else:                    # couple: F_a + F_b = 0, z_a F_a + z_b F_b = M (P_beta, -P_alpha)
            ua += s / (za - zb)
            ub += -s / (za - zb)
    return (ua, ub), keep


def _ross_unbalance(scn, plant) -> tuple[tuple[complex, complex], list]:
    """Plane unbalances [kg m] of a ROSS plant's contact loop from the scenario's unbalance
    forces on a plane's input-equivalent channels ``[d_i_x<P>, d_i_y<P>]`` (amplitude [A per
    (rad/s)^2] times the plane's ``k_i``: ``U`` [kg m]); the disturbances left (None in place
    of those taken)."""
    planes = {(f"d_i_x{p}", f"d_i_y{p}"): j for j, p in enumerate(("A", "B"))}
    ki = plant.ross_amb["k_i"]
    u = [0j, 0j]
    keep = []
    for i, d in enumerate(scn.disturbances):
        if d.where != "input":
            keep.append(d)
            continue
        ch = tuple(d.channels)
        if d.type != "unbalance" or d.kind != "force" or ch not in planes:
            raise ScenarioError(f"disturbance[{i}]", d.type,
                                "with touchdown = 'contact' on a ROSS rotor: sensor "
                                "disturbances, unbalance runouts and unbalance forces on "
                                "[d_i_xA, d_i_yA] or [d_i_xB, d_i_yB] (the flexible rotor "
                                "has no other input for forces)")
        h = d.harmonic
        if h.whirl != "forward" or h.order != 1:
            raise ScenarioError(f"disturbance[{i}].whirl", h.whirl,
                                "a forward 1x unbalance with touchdown = 'contact'")
        keep.append(None)
        j = planes[ch]
        u[j] += ki[j] * h.amplitude * complex(math.cos(h.phase_rad), math.sin(h.phase_rad))
    return (u[0], u[1]), keep


def contact_plan(scn, plant) -> ContactPlan:
    """The contact model of a scenario's plant (refused with the reason: MBC500, ROSS, ...)
    and its exogenous ``power`` and ``i_ff``."""
    from ..plants.drop import refuse_contact

    refuse_contact(plant)
    if getattr(plant, "ross_model", None) is not None:
        from ..plants.flex_drop import flex_contact_model

        uab, keep = _ross_unbalance(scn, plant)
        model = flex_contact_model(plant, scn.actuator, scn.backup_bearing, unbalance=uab)
        kind = "flex_rotor"
    else:
        if scn.actuator and scn.actuator.get("force", "nonlinear") != "nonlinear":
            raise ScenarioError("actuator.force", scn.actuator["force"],
                                "'nonlinear' (the linear law is for ROSS rotors: flex_rotor)")
        p = plant.rigid_rotor
        uab, keep = _unbalance(scn, plant, (p.l_m_m, -p.l_m_m))
        model = contact_model(plant, scn.actuator, scn.backup_bearing, unbalance=uab)
        kind = "nl_rotor"
    t_pow = min((e.t_s for e in scn.events if e.type == "power_loss"), default=math.inf)
    dt = scn.dt_s
    w = model.weight_current_a

    def power(t):
        return (t < t_pow - 1e-9 * dt).astype(float)[:, None]

    def i_ff(t):
        return np.broadcast_to(w, (len(t), 4)).copy()

    return ContactPlan(model, keep, {"power": (1, power), "i_ff": (4, i_ff)}, scn.substeps,
                       kind)


def controller_off_s(events) -> float:
    """The first ``controller_off`` time [s] of a scenario's events (inf: none)."""
    return min((e.t_s for e in events if e.type == "controller_off"), default=math.inf)


def add_contact_plant(b, plan: ContactPlan, u_sig: str, events, spin0_hz: float) -> str:
    """The nonlinear path in place of the plant block (module docstring); returns ``y_p``."""
    m = plan.model
    for name, (wd, _) in plan.exo.items():
        b.signal(name, wd)
    b.gain(PLANT_ENTRY, m.command_to_current, u=u_sig, y="i_ref")  # where loops break
    b.sum("i_tot", [("i_ref", 1.0), ("i_ff", 1.0)])
    off = controller_off_s(events)
    if math.isfinite(off):
        b.gate("i_cmd", "i_tot", t_on_s=0.0, t_off_s=off)
        b.specs[-1].name = FAULT_GATE + "i_cmd"
    else:
        b.sum("i_cmd", [("i_tot", 1.0)])
    if plan.kind == "flex_rotor":   # a ROSS rotor, levitated in its static deflection
        b.flex_rotor("rotor", m.rotor.params(), u=["i_cmd", "power"], y="rotor",
                     substeps=plan.substeps, error_check=True,
                     initial={"eta": m.eta0, "spin0_hz": float(spin0_hz)})
        a, c = flex.output_spans(2)["sensor"]
        b.gain("sensors", m.outputs_from_rotor, u=f"rotor[{a}:{c}]", y="y_p")
    else:
        b.nl_rotor("rotor", m.rotor.params(), u=["i_cmd", "power"], y="rotor",
                   substeps=plan.substeps, error_check=True,
                   initial={"spin0_hz": float(spin0_hz)})
        b.gain("sensors", m.outputs_from_rotor, u="rotor[0:8]", y="y_p")
    for name, (a, c, _) in plan.signals.items():
        b.sum(name, [(f"rotor[{a}:{c}]", 1.0)])
    return "y_p"


def add_sensor_faults(b, events, plant, ym_raw: str, ym: str) -> bool:
    """``ym`` from ``ym_raw`` with each lost sensor gated off at its time (False: no
    ``sensor_lost`` event, nothing added)."""
    lost = {}
    for i, e in enumerate(events):
        if e.type != "sensor_lost":
            continue
        if e.channel not in plant.outputs:
            raise ScenarioError(f"event[{i}].channel", e.channel,
                                f"a measured output of the plant: one of {list(plant.outputs)}")
        j = list(plant.outputs).index(e.channel)
        lost[j] = min(lost.get(j, math.inf), e.t_s)
    if not lost:
        return False
    refs = []
    for j in range(len(plant.outputs)):
        if j in lost:
            b.gate(f"{ym}_lost{j}", f"{ym_raw}[{j}:{j + 1}]", t_on_s=0.0, t_off_s=lost[j])
            b.specs[-1].name = f"{FAULT_GATE}{ym}{j}"
            refs.append(f"{ym}_lost{j}")
        else:
            refs.append(f"{ym_raw}[{j}:{j + 1}]")
    b.gain("sensor_faults", np.eye(len(refs)), u=refs, y=ym)
    return True


def healthy_program(b):
    """The loop before the faults: ``b`` built again with every event gate held on (None if
    it has none). What the certificate and the stability report read (its own block specs:
    the python-control twin reads them too)."""
    if not any(s.name.startswith(FAULT_GATE) for s in b.specs):
        return None
    hb = copy.copy(b)
    # on from before any time the analyses read (the plug-ins-off report reads t = -1 s)
    hb.specs = [replace(s, data={**s.data, "t_on": -math.inf, "t_off": math.inf})
                if s.name.startswith(FAULT_GATE) else s for s in b.specs]
    return hb.build()
