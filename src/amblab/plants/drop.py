"""A rotor past its linear model: nonlinear actuators and backup bearings (issue 25).

The parameters of :mod:`amblab.sim.blocks.nl_rotor` (a rigid rotor with two bearing planes,
each a differential AMB pair and a backup bearing) as three small records, and what a plant
must declare to take ``[limits] touchdown = "contact"``.

* :class:`Actuator`: gap, bias current and the force constant of the pair, or the pair from the
  linear plant's ``k_i``, ``k_x`` and its gap (:meth:`Actuator.from_stiffness`: ``i0 = k_x g0 /
  k_i``, ``k = k_i g0^2 / (4 i0)``, Schweitzer & Maslen (2009) Eq. 2.41 solved for ``i0``,
  ``k``); saturation force, coil, voltage amplifier.
* :class:`BackupBearing`: clearance (smaller than the gap), contact law and its stiffness and
  damping (``zeta`` of the plane's mass on the contact stiffness, or ``d_c`` directly),
  friction, race.
* :class:`DropRotor`: mass properties, plane positions, gravity, spin, unbalance; ``params()``
  the block's parameter mapping; :func:`xu2017_drop_rotor` the Xu, Chen & Liu (2017) rotor
  (Table 1 mass properties, ``k_i``, ``k_x``, AMB planes at ``+/- l_m``) with the gap, coil,
  amplifier and backup bearing *assumed* (Table 1 gives none; values in the function).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ConfigError, ScenarioError

__all__ = ["Actuator", "BackupBearing", "DropRotor", "xu2017_drop_rotor", "contact_refusal",
           "refuse_contact", "CONTACT_PLANTS", "ContactModel", "contact_model"]

#: plant presets whose bearing planes take physical forces (rigid rotor: forces at the centre
#: of mass mapped to the planes; ROSS: forces at the bearing nodes)
CONTACT_PLANTS = ("xu2017", "ross rotor")


@dataclass
class Actuator:
    """A differential AMB pair per axis (both axes of both planes alike).

    Attributes
    ----------
    gap_m : float
        Nominal air gap ``g0`` [m].
    bias_a : float
        Bias current ``i0`` [A].
    k_mag_n_m2_a2 : float
        Force constant ``k`` of one magnet, ``F = k i^2 / g^2`` [N m^2 / A^2].
    f_sat_n : float
        Force of one magnet at flux saturation, ``A B_sat^2 / mu0`` [N] (0: no saturation).
    coil_l_h, coil_r_ohm : float
        Coil inductance [H] and resistance [Ohm].
    amp_ka_v_a : float
        Amplifier current-loop gain [V/A] (current bandwidth ``(K_a + R) / L`` [rad/s]).
    amp_v_max : float
        Amplifier voltage limit [V].
    inductance_gap : bool
        Each magnet's inductance ``L(g) = L0 g0 / g`` with its motional EMF (``coil_l_h``
        is ``L0``, at the nominal gap); False: constant.
    """

    gap_m: float
    bias_a: float
    k_mag_n_m2_a2: float
    f_sat_n: float = 0.0
    coil_l_h: float = 0.01
    coil_r_ohm: float = 1.0
    amp_ka_v_a: float = 100.0
    amp_v_max: float = 100.0
    inductance_gap: bool = False

    @classmethod
    def from_stiffness(cls, k_i_n_per_a: float, k_x_n_per_m: float, gap_m: float,
                       **kw) -> Actuator:
        """The pair whose linearization is ``k_i``, ``k_x`` at gap ``g0``.

        ``k_i = 4 k i0 / g0^2``, ``k_x = 4 k i0^2 / g0^3`` (Schweitzer & Maslen (2009)
        Eq. 2.41) give ``i0 = k_x g0 / k_i`` and ``k = k_i g0^2 / (4 i0)``.
        """
        if not (k_i_n_per_a > 0 and k_x_n_per_m > 0 and gap_m > 0):
            raise ConfigError("actuator.k_i/k_x/gap_m", (k_i_n_per_a, k_x_n_per_m, gap_m),
                              "k_i [N/A], k_x [N/m] and the gap [m] > 0")
        i0 = k_x_n_per_m * gap_m / k_i_n_per_a
        return cls(gap_m=gap_m, bias_a=i0, k_mag_n_m2_a2=k_i_n_per_a * gap_m**2 / (4 * i0),
                   **kw)

    @property
    def k_i_n_per_a(self) -> float:
        """Current stiffness of the pair at the centre [N/A]."""
        return 4 * self.k_mag_n_m2_a2 * self.bias_a / self.gap_m**2

    @property
    def k_x_n_per_m(self) -> float:
        """Displacement (negative) stiffness of the pair at the centre [N/m]."""
        return 4 * self.k_mag_n_m2_a2 * self.bias_a**2 / self.gap_m**3

    def force(self, s_m: float, i_a: float) -> float:
        """Force of the pair [N] at displacement ``s`` [m], control current ``i`` [A]
        (Schweitzer & Maslen (2009) Eq. 2.40, unsaturated): a reference for the tests."""
        k, g0, i0 = self.k_mag_n_m2_a2, self.gap_m, self.bias_a
        return k * ((i0 + i_a) ** 2 / (g0 - s_m) ** 2 - (i0 - i_a) ** 2 / (g0 + s_m) ** 2)


@dataclass
class BackupBearing:
    """The backup (touchdown) bearing of each plane.

    Attributes
    ----------
    clearance_m : float
        Radial clearance ``c_b`` [m] (smaller than the magnetic gap).
    k_c : float
        Contact stiffness [N/m] (linear) or [N/m^1.5] (Hertz).
    d_c : float
        Contact damping [N s/m] (linear) or Hunt & Crossley's [N s/m^2.5] (Hertz).
    law : str
        ``"linear"`` (Kelvin-Voigt) or ``"hertz"`` (Hunt & Crossley).
    mu : float
        Coulomb friction coefficient rotor / inner race [-].
    v_eps_m_s : float
        Regularization of the friction's sign, ``tanh(v / v_eps)`` [m/s].
    r_rotor_m : float
        Rotor radius at the backup bearing [m].
    j_race_kg_m2 : float
        Inner race (with its rolling elements) inertia [kg m^2]; 0: the race is fixed.
    race_visc_n_m_s, race_coulomb_n_m : float
        The race's own bearing drag, viscous [N m s] and Coulomb [N m].
    w_eps_rad_s : float
        Regularization of the race's Coulomb drag [rad/s].
    """

    clearance_m: float
    k_c: float = 1e8
    d_c: float = 0.0
    law: str = "linear"
    mu: float = 0.1
    v_eps_m_s: float = 1e-3
    r_rotor_m: float = 0.025
    j_race_kg_m2: float = 0.0
    race_visc_n_m_s: float = 0.0
    race_coulomb_n_m: float = 0.0
    w_eps_rad_s: float = 1.0

    def with_zeta(self, zeta: float, plane_mass_kg: float) -> BackupBearing:
        """The linear contact with damping ratio ``zeta`` for a plane mass [kg]:
        ``d_c = 2 zeta sqrt(k_c m)``."""
        if not 0 <= zeta < 1 or self.law != "linear":
            raise ConfigError("backup.zeta", zeta, "0 <= zeta < 1 with law = 'linear'")
        return replace(self, d_c=2 * zeta * math.sqrt(self.k_c * plane_mass_kg))


@dataclass
class DropRotor:
    """A rigid rotor on two bearing planes with nonlinear AMBs and backup bearings.

    Attributes
    ----------
    m_kg, it_kg_m2, ip_kg_m2 : float
        Mass [kg], transverse and polar moments of inertia [kg m^2].
    z_a_m, z_b_m : float
        Axial positions of planes A and B from the centre of mass [m].
    actuator : Actuator
    backup : BackupBearing
    g_m_s2 : float
        Gravity along ``-y`` [m/s^2].
    spin_free : bool
        The spin follows the friction torques (else a drive holds the profile's speed).
    unbalance_kg_m : tuple of float
        Static unbalance at planes A and B [kg m]; ``unbalance_a_phase_rad``,
        ``unbalance_b_phase_rad`` their phases at spin angle 0 [rad].
    """

    m_kg: float
    it_kg_m2: float
    ip_kg_m2: float
    z_a_m: float
    z_b_m: float
    actuator: Actuator
    backup: BackupBearing
    g_m_s2: float = 9.81
    spin_free: bool = False
    unbalance_kg_m: tuple[float, float] = (0.0, 0.0)
    unbalance_b_phase_rad: float = 0.0
    unbalance_a_phase_rad: float = 0.0
    extra: dict = field(default_factory=dict)

    def params(self) -> dict:
        """The :mod:`amblab.sim.blocks.nl_rotor` parameter mapping."""
        a, c = self.actuator, self.backup
        if c.law not in ("linear", "hertz"):
            raise ConfigError("backup.law", c.law, "'linear' or 'hertz'")
        return dict(m_kg=self.m_kg, it_kg_m2=self.it_kg_m2, ip_kg_m2=self.ip_kg_m2,
                    g_m_s2=self.g_m_s2, z_a_m=self.z_a_m, z_b_m=self.z_b_m,
                    k_mag_n_m2_a2=a.k_mag_n_m2_a2, gap_m=a.gap_m, bias_a=a.bias_a,
                    f_sat_n=a.f_sat_n, coil_l_h=a.coil_l_h, coil_r_ohm=a.coil_r_ohm,
                    amp_ka_v_a=a.amp_ka_v_a, amp_v_max=a.amp_v_max,
                    clearance_m=c.clearance_m, k_c=c.k_c, d_c=c.d_c,
                    law=0 if c.law == "linear" else 1, mu=c.mu, v_eps_m_s=c.v_eps_m_s,
                    r_rotor_m=c.r_rotor_m, j_race_kg_m2=c.j_race_kg_m2,
                    race_visc_n_m_s=c.race_visc_n_m_s, race_coulomb_n_m=c.race_coulomb_n_m,
                    w_eps_rad_s=c.w_eps_rad_s, spin_free=int(bool(self.spin_free)),
                    unbalance_a_kg_m=self.unbalance_kg_m[0],
                    unbalance_b_kg_m=self.unbalance_kg_m[1],
                    unbalance_b_phase_rad=self.unbalance_b_phase_rad,
                    unbalance_a_phase_rad=self.unbalance_a_phase_rad,
                    inductance_gap=int(bool(a.inductance_gap)))

    def plane_mass_kg(self, plane: int = 0) -> float:
        """The rotor mass a plane carries statically [kg] (lever rule)."""
        za, zb = self.z_a_m, self.z_b_m
        return self.m_kg * (abs(zb) if plane == 0 else abs(za)) / abs(zb - za)


def xu2017_drop_rotor(**kw) -> DropRotor:
    """The Xu, Chen & Liu (2017) rotor (Table 1) on nonlinear AMBs and backup bearings.

    Table 1 gives ``m = 57 kg``, ``J_r = 0.62``, ``J_z = 0.82 kg m^2``, ``l_m = 0.113 m``,
    ``k_i = 450 N/A``, ``k_x = 2.5e6 N/m``. Assumed here (not in the paper): gap
    ``g0 = 0.4 mm`` (so ``i0 = 2.22 A``), coil 10 mH / 1 Ohm, amplifier 150 V/A (current
    bandwidth 2.4 kHz) limited to 150 V, saturation force 4 x the bias force of one magnet,
    backup clearance 0.2 mm (half the gap), linear contact ``1e8 N/m`` at ``zeta = 0.2``,
    ``mu = 0.1``, rotor radius 25 mm, race 2e-4 kg m^2 with 2e-3 N m s viscous and 0.02 N m
    Coulomb drag. Keyword arguments replace :class:`DropRotor` fields.
    """
    from .rigid_rotor import xu2017_params

    p = xu2017_params()
    act = Actuator.from_stiffness(p.k_i_n_per_a, p.k_x_n_per_m, 4e-4, coil_l_h=0.01,
                                  coil_r_ohm=1.0, amp_ka_v_a=150.0, amp_v_max=150.0)
    f_bias = act.k_mag_n_m2_a2 * act.bias_a**2 / act.gap_m**2
    act = replace(act, f_sat_n=4.0 * f_bias)
    back = BackupBearing(clearance_m=2e-4, k_c=1e8, mu=0.1, r_rotor_m=0.025, v_eps_m_s=1e-2,
                         j_race_kg_m2=2e-4, race_visc_n_m_s=2e-3, race_coulomb_n_m=0.02)
    back = back.with_zeta(0.2, p.m_kg / 2)
    d = dict(m_kg=p.m_kg, it_kg_m2=p.j_r_kg_m2, ip_kg_m2=p.j_z_kg_m2, z_a_m=p.l_m_m,
             z_b_m=-p.l_m_m, actuator=act, backup=back)
    d.update(kw)
    return DropRotor(**d)


def contact_refusal(plant) -> str | None:
    """Why a plant cannot take ``touchdown = "contact"`` (None: it can).

    A contact force needs bearing planes that take physical forces and the rotor's mass
    properties, carried by the rigid rotor of :mod:`amblab.sim.blocks.nl_rotor`: the Xu
    (2017) rigid rotor declares them (``Plant.rigid_rotor``: forces at the centre of mass
    mapped to its stator planes); a ROSS plant with two bearings carries its modal model
    (forces at the bearing nodes; :mod:`amblab.sim.blocks.flex_rotor`). The MBC500's
    identified axes take input-equivalent voltages and declare no mass.
    """
    name = str(getattr(plant, "name", "")).lower()
    if getattr(plant, "rigid_rotor", None) is not None:
        return None
    if name.startswith("mbc500"):
        return ("the MBC500's identified axes take input-equivalent voltages [V], not forces "
                "at its bearing planes, and it has no mass properties: a backup-bearing "
                "contact force has nowhere to enter")
    if getattr(plant, "ross_model", None) is not None:
        # a ROSS rotor: the flexible block (flex_rotor, plants/flex_drop.py) carries it
        n = len(getattr(plant, "ross_nodes", {}).get("bearings", {}))
        if n == 2 and getattr(plant, "ross_amb", None) is not None:
            return None
        return (f"a ROSS rotor in contact runs on two bearings (this one has {n}): the drop "
                "report reads planes A and B")
    return (f"plant {name!r} declares no bearing-plane force inputs and mass properties "
            f"(Plant.rigid_rotor; plants that do: preset xu2017)")


def refuse_contact(plant, field_name: str = "limits.touchdown") -> None:
    """:class:`ScenarioError` if the plant cannot take a contact model (see
    :func:`contact_refusal`)."""
    why = contact_refusal(plant)
    if why is not None:
        raise ScenarioError(field_name, "contact", f"a plant with force inputs at its "
                            f"bearing planes: {why}")


@dataclass
class ContactModel:
    """The nonlinear rotor standing in for a rigid-rotor plant's linear path.

    Attributes
    ----------
    rotor : DropRotor
        What :mod:`amblab.sim.blocks.nl_rotor` simulates (planes A, B at the plant's stator
        planes ``+l_m``, ``-l_m``; the backup bearings there too).
    command_to_current : ndarray, shape (4, n_inputs)
        ``i_cmd [A] (A x, A y, B x, B y) = K u`` from the plant's control inputs (the
        amplifiers' DC gain ``k_w`` [A/V]; the nonlinear amplifier's current loop replaces
        their first-order lag, its bandwidth ``(K_a + R) / L`` set to ``omega_w``).
    weight_current_a : ndarray, shape (4,)
        Current feed-forward holding the rotor's weight at the centre [A] (constant).
    outputs_from_rotor : ndarray, shape (n_outputs, 8)
        The plant's measured outputs from the block's first 8 outputs ``x_a, y_a, x_b, y_b
        [m], i_ax, i_ay, i_bx, i_by [A]``: the sensors ``k_s x(z_s)`` of the rigid body at
        ``+-l_s`` (exact for a rigid rotor) and the coil control currents.
    spin_free : bool
    notes : list of str
        What was assumed (the values the plant does not declare).
    """

    rotor: DropRotor
    command_to_current: np.ndarray
    weight_current_a: np.ndarray
    outputs_from_rotor: np.ndarray
    spin_free: bool
    notes: list = field(default_factory=list)

    def describe(self) -> dict:
        """JSON-able parameters (``meta["contact"]``)."""
        a, c, r = self.rotor.actuator, self.rotor.backup, self.rotor
        return {"model": "nl_rotor (rigid rotor, nonlinear AMB pairs, backup bearings)",
                "actuator": {"gap_m": a.gap_m, "bias_a": a.bias_a, "k_i_n_per_a":
                             a.k_i_n_per_a, "k_x_n_per_m": a.k_x_n_per_m,
                             "saturation_force_n": a.f_sat_n, "coil_l_h": a.coil_l_h,
                             "coil_r_ohm": a.coil_r_ohm, "amp_gain_v_per_a": a.amp_ka_v_a,
                             "inductance": "gap" if a.inductance_gap else "constant",
                             "amp_voltage_v": a.amp_v_max},
                "backup_bearing": {"clearance_m": c.clearance_m, "contact": c.law,
                                   "stiffness": c.k_c, "damping": c.d_c, "friction": c.mu,
                                   "friction_velocity_m_s": c.v_eps_m_s,
                                   "rotor_radius_m": c.r_rotor_m,
                                   "race_inertia_kg_m2": c.j_race_kg_m2,
                                   "race_viscous_n_m_s": c.race_visc_n_m_s,
                                   "race_coulomb_n_m": c.race_coulomb_n_m},
                "planes_z_m": [r.z_a_m, r.z_b_m], "gravity_m_s2": r.g_m_s2,
                "spin": "free" if self.spin_free else "driven",
                "unbalance_kg_m": list(r.unbalance_kg_m),
                "unbalance_phase_rad": [r.unbalance_a_phase_rad, r.unbalance_b_phase_rad],
                "notes": list(self.notes)}


def _bad(fld: str, value, allowed: str) -> ScenarioError:
    return ScenarioError(fld, value, allowed)


def contact_model(plant, actuator: dict | None = None, backup: dict | None = None, *,
                  unbalance: tuple[complex, complex] = (0j, 0j)) -> ContactModel:
    """The nonlinear rotor of a plant that declares ``rigid_rotor`` (:class:`ContactModel`).

    Parameters
    ----------
    plant : Plant
        Refused (:class:`ScenarioError` naming ``limits.touchdown`` and why) unless it
        declares ``rigid_rotor`` (:func:`contact_refusal`).
    actuator, backup : dict, optional
        Validated ``[actuator]`` / ``[backup_bearing]`` values
        (:mod:`amblab.scenario.contact`); missing keys take the plant's values (``k_i``,
        ``k_x``, ``k_w``, ``omega_w``, mass properties) and else those assumed by
        :func:`xu2017_drop_rotor` (gap 0.4 mm, 10 mH, 1 Ohm, 150 V, ...).
    unbalance : (complex, complex)
        Unbalance of planes A and B ``U e^(j phase)`` [kg m] (the scenario's unbalance
        forces, converted by the runner).
    """
    refuse_contact(plant)
    p = plant.rigid_rotor
    act, bb = dict(actuator or {}), dict(backup or {})
    ref = xu2017_drop_rotor()
    ra, rb = ref.actuator, ref.backup
    notes = []
    gap = act.get("gap_m", ra.gap_m)
    if "gap_m" not in act:
        notes.append(f"gap {gap * 1e3:g} mm assumed (the plant declares none)")
    ki, kx = p.k_i_n_per_a, p.k_x_n_per_m
    i0 = act.get("bias_a", kx * gap / ki)   # Schweitzer & Maslen (2009) Eq. 2.41: k_x/k_i
    kmag = ki * gap**2 / (4 * i0)           # k_i = 4 k i0 / g0^2
    coil_l = act.get("coil_l_h", ra.coil_l_h)
    coil_r = act.get("coil_r_ohm", ra.coil_r_ohm)
    if "amp_gain_v_per_a" in act:
        ka = act["amp_gain_v_per_a"]
    else:   # the current loop's bandwidth (K_a + R) / L equal to the plant's omega_w
        ka = p.omega_w_rad_s * coil_l - coil_r
        if ka < 0:
            raise _bad("actuator.coil_l_h", coil_l,
                       f"an inductance with omega_w L >= R ({p.omega_w_rad_s} rad/s x L >= "
                       f"{coil_r} Ohm), or give actuator.amp_gain_v_per_a")
    f_bias = kmag * i0**2 / gap**2
    fsat = act.get("saturation_force_n", 4.0 * f_bias)
    a = Actuator(gap_m=gap, bias_a=i0, k_mag_n_m2_a2=kmag, f_sat_n=fsat, coil_l_h=coil_l,
                 coil_r_ohm=coil_r, amp_ka_v_a=ka,
                 amp_v_max=act.get("amp_voltage_v", ra.amp_v_max),
                 inductance_gap=act.get("inductance", "constant") == "gap")
    cb = bb.get("clearance_m", 0.5 * gap)
    if not cb < gap:
        raise _bad("backup_bearing.clearance_m", cb,
                   f"a backup clearance smaller than the magnetic gap actuator.gap_m = {gap} m")
    law = bb.get("contact", "linear")
    kc = bb.get("stiffness", rb.k_c)
    m_plane = p.m_kg / 2
    if "damping" in bb:
        dc = bb["damping"]
    elif law == "linear":   # d_c = 2 zeta sqrt(k_c m) on the plane's mass (half the rotor)
        dc = 2 * bb.get("damping_ratio", 0.2) * math.sqrt(kc * m_plane)
    else:
        dc = 0.0
    c = BackupBearing(clearance_m=cb, k_c=kc, d_c=dc, law=law, mu=bb.get("friction", rb.mu),
                      v_eps_m_s=bb.get("friction_velocity_m_s", rb.v_eps_m_s),
                      r_rotor_m=bb.get("rotor_radius_m", rb.r_rotor_m),
                      j_race_kg_m2=bb.get("race_inertia_kg_m2", rb.j_race_kg_m2),
                      race_visc_n_m_s=bb.get("race_viscous_n_m_s", rb.race_visc_n_m_s),
                      race_coulomb_n_m=bb.get("race_coulomb_n_m", rb.race_coulomb_n_m))
    free = bb.get("spin", "free") == "free"
    za, zb = p.l_m_m, -p.l_m_m
    rot = DropRotor(m_kg=p.m_kg, it_kg_m2=p.j_r_kg_m2, ip_kg_m2=p.j_z_kg_m2, z_a_m=za,
                    z_b_m=zb, actuator=a, backup=c, g_m_s2=bb.get("gravity_m_s2", 9.81),
                    spin_free=free, unbalance_kg_m=(abs(unbalance[0]), abs(unbalance[1])),
                    unbalance_a_phase_rad=float(np.angle(unbalance[0])),
                    unbalance_b_phase_rad=float(np.angle(unbalance[1])))
    rot.params()  # the law checked
    # plant inputs v_ax, v_bx, v_ay, v_by [V] -> i_cmd (A x, A y, B x, B y) [A]
    k = np.zeros((4, 4))
    for row, col in enumerate((0, 2, 1, 3)):
        k[row, col] = p.k_w_a_per_v
    w = np.zeros(4)
    w[1] = p.m_kg * rot.g_m_s2 * abs(zb) / (za - zb) / a.k_i_n_per_a
    w[3] = p.m_kg * rot.g_m_s2 * abs(za) / (za - zb) / a.k_i_n_per_a
    # outputs s_ax, s_bx, s_ay, s_by [V] (sensors at +l_s, -l_s), i_ax, i_bx, i_ay, i_by [A]
    out = np.zeros((8, 8))
    for j, zs in enumerate((p.l_s_m, -p.l_s_m)):
        wa, wb = (zs - zb) / (za - zb), (za - zs) / (za - zb)   # x(z) of the rigid body
        out[j, 0], out[j, 2] = p.k_s_v_per_m * wa, p.k_s_v_per_m * wb       # s_ax / s_bx
        out[2 + j, 1], out[2 + j, 3] = p.k_s_v_per_m * wa, p.k_s_v_per_m * wb  # s_ay / s_by
    for row, col in enumerate((4, 6, 5, 7)):   # i_ax, i_bx, i_ay, i_by
        out[4 + row, col] = 1.0
    notes += [f"coil {coil_l * 1e3:g} mH / {coil_r:g} Ohm, amplifier {a.amp_ka_v_a:.4g} V/A "
              f"(current bandwidth (K_a + R)/L = {(a.amp_ka_v_a + coil_r) / coil_l:.6g} "
              f"rad/s) limited to {a.amp_v_max:g} V",
              "backup bearings at the AMB stator planes (+-l_m)",
              "the rotor's weight held by a constant current feed-forward (the linear plant "
              "has no gravity)"]
    return ContactModel(rot, k, w, out, free, notes)
