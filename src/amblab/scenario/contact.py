"""The ``[actuator]`` and ``[backup_bearing]`` tables of a scenario (issue 25).

Read with ``[limits] touchdown = "contact"``: the runner replaces the plant's linear
force-current path by the nonlinear rotor :mod:`amblab.sim.blocks.nl_rotor` (differential
AMB pairs with bias, saturation, coils and voltage amplifiers; backup bearings) built by
:func:`amblab.plants.drop.contact_model`. Every key is optional; the defaults come from the
plant where it declares them (``k_i``, ``k_x``, the amplifiers' DC gain and bandwidth, the
mass properties) and otherwise from :func:`amblab.plants.drop.xu2017_drop_rotor`'s assumed
values (a ROSS plant on two bearings: the flexible :mod:`amblab.sim.blocks.flex_rotor` built
by :func:`amblab.plants.flex_drop.flex_contact_model`, whose assumed values it states)::

    [actuator]
    gap_m = 4e-4               # nominal air gap g0 [m]
    bias_a = 2.22              # bias current i0 [A] (default k_x g0 / k_i: the plant's k_x)
    coil_l_h = 0.01            # coil inductance [H]
    coil_r_ohm = 1.0           # coil resistance [Ohm]
    amp_voltage_v = 150.0      # amplifier voltage limit [V]
    amp_gain_v_per_a = 15.83   # current-loop gain K_a [V/A] (default: omega_w L - R, the
                               #   plant's amplifier bandwidth omega_w)
    saturation_force_n = 1400  # force of one magnet at flux saturation [N] (0: off;
                               #   default 4 x the bias force)
    inductance = "constant"    # | "gap": L(g) = L0 g0 / g per magnet, with its motional
                               #   EMF (coil_l_h is L0)
    force = "nonlinear"        # | "linear": f = k_i i + k_x x, cut at a power loss (ROSS
                               #   rotors only: flex_rotor's amode 0)

    [backup_bearing]
    clearance_m = 2e-4         # radial clearance c_b [m] (< gap_m)
    contact = "linear"         # "linear" (Kelvin-Voigt) | "hertz" (Hunt & Crossley)
    stiffness = 1e8            # [N/m] (linear) or [N/m^1.5] (hertz)
    damping_ratio = 0.2        # linear: d_c = 2 zeta sqrt(k_c m_plane) (or damping = d_c
                               #   [N s/m], hertz: [N s/m^2.5])
    friction = 0.1             # Coulomb friction coefficient rotor / inner race
    friction_velocity_m_s = 0.01   # regularization of the friction's sign [m/s]
    rotor_radius_m = 0.025     # rotor radius at the backup bearing [m]
    race_inertia_kg_m2 = 2e-4  # inner race with its rolling elements (0: fixed race)
    race_viscous_n_m_s = 2e-3  # the race's own bearing drag, viscous [N m s]
    race_coulomb_n_m = 0.02    #   and Coulomb [N m]
    spin = "free"              # "free": the spin follows the friction torques (spin-down);
                               #   "driven": the speed profile holds it
    gravity_m_s2 = 9.81        # along -y

:func:`contact_tables` validates both (:class:`~amblab.errors.ScenarioError` naming
``actuator.<key>`` / ``backup_bearing.<key>``); the checks that need the plant (``c_b <
g0``) are made when the loop is built, before anything is simulated.
"""

from __future__ import annotations

from collections.abc import Mapping

from .. import validate
from ..errors import ScenarioError

__all__ = ["contact_tables", "ACTUATOR_KEYS", "BACKUP_KEYS"]

#: key -> (lower bound, open) of the [actuator] table (all [SI] numbers)
ACTUATOR_KEYS = {"gap_m": (0.0, True), "bias_a": (0.0, True), "coil_l_h": (0.0, True),
                 "coil_r_ohm": (0.0, False), "amp_voltage_v": (0.0, True),
                 "amp_gain_v_per_a": (0.0, False), "saturation_force_n": (0.0, False)}
BACKUP_KEYS = {"clearance_m": (0.0, True), "stiffness": (0.0, True),
               "damping_ratio": (0.0, False), "damping": (0.0, False),
               "friction": (0.0, False), "friction_velocity_m_s": (0.0, True),
               "rotor_radius_m": (0.0, True), "race_inertia_kg_m2": (0.0, False),
               "race_viscous_n_m_s": (0.0, False), "race_coulomb_n_m": (0.0, False),
               "gravity_m_s2": (0.0, False)}
_CHOICES = {"contact": ("linear", "hertz"), "spin": ("free", "driven")}
_ACT_CHOICES = {"inductance": ("constant", "gap"), "force": ("nonlinear", "linear")}


def _numbers(table: Mapping, fld: str, keys: dict, extra: tuple[str, ...] = ()) -> dict:
    validate.check_keys(table, fld, tuple(keys) + extra, ScenarioError)
    return {k: float(validate.table_number(table, k, fld, lo=lo, lo_open=op, error=ScenarioError))
            for k, (lo, op) in keys.items() if k in table}


def contact_tables(d: Mapping, touchdown: str) -> tuple[dict, dict]:
    """The validated ``[actuator]`` and ``[backup_bearing]`` tables (only the keys given).

    Both tables are refused unless ``[limits] touchdown = "contact"`` (they describe the
    nonlinear path the runner builds then).
    """
    out = []
    for key in ("actuator", "backup_bearing"):
        raw = d.get(key)
        if raw is None:
            out.append({})
            continue
        table = validate.mapping(raw, key, ScenarioError)
        if touchdown != "contact":
            raise ScenarioError(key, dict(table), "a table used with [limits] touchdown = "
                                "'contact' only (the nonlinear actuator and backup bearings)")
        if key == "actuator":
            vals = _numbers(table, key, ACTUATOR_KEYS, tuple(_ACT_CHOICES))
            for ck, opts in _ACT_CHOICES.items():
                if ck in table:
                    vals[ck] = validate.choice(table[ck], f"{key}.{ck}", opts, ScenarioError)
            out.append(vals)
            continue
        vals = _numbers(table, key, BACKUP_KEYS, tuple(_CHOICES))
        for ck, opts in _CHOICES.items():
            if ck in table:
                vals[ck] = validate.choice(table[ck], f"{key}.{ck}", opts, ScenarioError)
        if "damping_ratio" in vals:
            if "damping" in vals:
                raise ScenarioError("backup_bearing.damping", vals["damping"],
                                    "damping_ratio or damping, not both")
            if vals.get("contact", "linear") != "linear":
                raise ScenarioError("backup_bearing.damping_ratio", vals["damping_ratio"],
                                    "with contact = 'linear' only (hertz: damping)")
            if not vals["damping_ratio"] < 1:
                raise ScenarioError("backup_bearing.damping_ratio", vals["damping_ratio"],
                                    "0 <= damping_ratio < 1")
        out.append(vals)
    return out[0], out[1]
