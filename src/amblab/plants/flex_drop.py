"""A ROSS (flexible) rotor past its linear model: its modal model in contact (issue 25).

The parameters of :mod:`amblab.sim.blocks.flex_rotor` from a plant made by
:func:`amblab.plants.ross.plant_from_ross`: the same reduction (the plant's mass-normalized
modes ``Phi`` at standstill, ``K_m = Phi^T K Phi``, ``C_m = Phi^T C Phi`` plus the plant's
modal damping ``2 zeta omega``, ``G_m = Phi^T G Phi``), the bearing planes at the AMB nodes
(the backup bearings there too), the sensors at the plant's sensor nodes, gravity as the
static force ``-g M r_y`` on the nodes (``f_g = Phi^T M r_y``), the actuators' linear
``k_i``, ``k_x`` the plant's.

* :class:`FlexDropRotor`: the modal matrices, the planes' actuators and backup bearing, the
  rotor's polar inertia (ROSS's ``rotor.Ip``) for a free spin; ``params()`` the block's
  mapping; :meth:`FlexDropRotor.static_equilibrium` the levitated state under gravity (the
  bearing nodes held at the centre: the modal deflection and the weight's currents, from
  the constrained static problem).
* :func:`flex_drop_rotor`: one from a ROSS plant, with the actuator per plane from the
  plant's ``k_i``, ``k_x`` and a gap (:meth:`Actuator.from_stiffness`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError
from .drop import Actuator, BackupBearing

__all__ = ["FlexDropRotor", "FlexContactModel", "flex_drop_rotor", "flex_contact_model",
           "ross_modal_matrices"]


def ross_modal_matrices(plant) -> dict:
    """The modal model of a ROSS plant as :mod:`flex_rotor` takes it.

    Returns ``k_modal``, ``c_modal``, ``g_modal`` (nm x nm), ``t_plane``, ``t_sensor`` (2
    per bearing x nm, rows x then y of each bearing, A first), ``f_gravity`` (nm), ``mass_kg``
    (``r_y^T M r_y`` of the lateral model), ``ip_kg_m2`` (ROSS's ``rotor.Ip``), ``labels``,
    ``k_i``, ``k_x`` (per bearing).

    Raises
    ------
    ConfigError
        The plant is not from :func:`~amblab.plants.ross.plant_from_ross`, or its ROSS
        bearings or seals change stiffness or damping with speed (the block holds ``K``,
        ``C`` at standstill; only the gyroscopic term follows the spin).
    """
    from .ross import _speed_dependent

    model = getattr(plant, "ross_model", None)
    amb = getattr(plant, "ross_amb", None)
    if model is None or amb is None:
        raise ConfigError("plant", getattr(plant, "name", plant),
                          "a plant from Plant.from_ross (its modal model)")
    if _speed_dependent(model.rotor):
        raise ConfigError("plant.rotor", "speed-dependent bearings or seals",
                          "a ROSS rotor whose stiffness and damping do not change with speed "
                          "(flex_rotor holds K, C at standstill)")
    phi = model.phi
    nodes = plant.ross_nodes
    labels = list(nodes["bearings"])
    tp = np.vstack([phi[model.dof(nodes["bearings"][lab], ax)] for lab in labels for ax in "xy"])
    ts = np.vstack([phi[model.dof(nodes["sensors"][lab], ax)] for lab in labels for ax in "xy"])
    r_y = np.zeros(phi.shape[0])
    r_y[1::4] = 1.0       # unit translation in y of every node (lateral DOFs x, y, a, b)
    k = phi.T @ model._k(0.0) @ phi
    c = phi.T @ model._c(0.0) @ phi + np.diag(2.0 * amb["zeta"] * model.omega_rad_s)
    return {"k_modal": k, "c_modal": c, "g_modal": phi.T @ model.g @ phi, "t_plane": tp,
            "t_sensor": ts, "f_gravity": phi.T @ model.m @ r_y,
            "mass_kg": float(r_y @ model.m @ r_y), "ip_kg_m2": float(model.rotor.Ip),
            "labels": labels, "k_i": np.asarray(amb["k_i"], float),
            "k_x": np.asarray(amb["k_x"], float)}


@dataclass
class FlexDropRotor:
    """A modal (flexible) rotor with an AMB and a backup bearing at each bearing node.

    Attributes
    ----------
    modal : dict
        :func:`ross_modal_matrices` (or the same keys by hand).
    actuators : list of Actuator
        One per plane (its ``k_i``, ``k_x`` are the linear law's).
    backup : BackupBearing
        Alike at every plane.
    nonlinear : bool
        The differential pairs with coils and amplifiers (``amode = 1``); False: the linear
        plant's ``f = k_i i + k_x s``, cut at a power loss.
    g_m_s2 : float
        Gravity along ``-y`` [m/s^2].
    spin_free : bool
        The spin follows the friction torques (else the profile's speed is held).
    unbalance_kg_m, unbalance_phase_rad : list of float
        Static unbalance per plane [kg m] and its phase at spin angle 0 [rad].
    """

    modal: dict
    actuators: list
    backup: BackupBearing
    nonlinear: bool = True
    g_m_s2: float = 9.81
    spin_free: bool = False
    unbalance_kg_m: list = field(default_factory=list)
    unbalance_phase_rad: list = field(default_factory=list)

    @property
    def planes(self) -> int:
        """Number of bearing planes."""
        return len(self.modal["t_plane"]) // 2

    def params(self) -> dict:
        """The :mod:`amblab.sim.blocks.flex_rotor` parameter mapping."""
        a, c, n = self.actuators, self.backup, self.planes
        if len(a) != n:
            raise ConfigError("actuators", len(a), f"{n} actuators, one per plane")
        if c.law not in ("linear", "hertz"):
            raise ConfigError("backup.law", c.law, "'linear' or 'hertz'")
        a0 = a[0]
        ub = list(self.unbalance_kg_m) or [0.0] * n
        ph = list(self.unbalance_phase_rad) or [0.0] * n
        m = self.modal
        return dict(
            g_m_s2=self.g_m_s2, ip_kg_m2=m["ip_kg_m2"], coil_l_h=a0.coil_l_h,
            coil_r_ohm=a0.coil_r_ohm, amp_ka_v_a=a0.amp_ka_v_a, amp_v_max=a0.amp_v_max,
            inductance_gap=int(bool(a0.inductance_gap)), clearance_m=c.clearance_m,
            k_c=c.k_c, d_c=c.d_c, law=0 if c.law == "linear" else 1, mu=c.mu,
            v_eps_m_s=c.v_eps_m_s, r_rotor_m=c.r_rotor_m, j_race_kg_m2=c.j_race_kg_m2,
            race_visc_n_m_s=c.race_visc_n_m_s, race_coulomb_n_m=c.race_coulomb_n_m,
            w_eps_rad_s=c.w_eps_rad_s, spin_free=int(bool(self.spin_free)),
            amode=int(bool(self.nonlinear)),
            k_mag_n_m2_a2=[x.k_mag_n_m2_a2 for x in a], gap_m=[x.gap_m for x in a],
            bias_a=[x.bias_a for x in a], f_sat_n=[x.f_sat_n for x in a],
            k_i_n_per_a=[x.k_i_n_per_a for x in a], k_x_n_per_m=[x.k_x_n_per_m for x in a],
            unbalance_kg_m=ub, unbalance_phase_rad=ph,
            **{k: m[k] for k in ("k_modal", "c_modal", "g_modal", "t_plane", "t_sensor",
                                 "f_gravity")})

    def static_equilibrium(self) -> tuple[np.ndarray, np.ndarray]:
        """The levitated rotor under gravity: modal deflection ``eta0`` and the currents
        ``i_ff`` [A] (2 per plane, A x, A y, ...) holding the weight with every bearing node
        at the centre.

        The constrained static problem ``K_m eta = -g f_g + T^T R``, ``T eta = 0`` (the
        reactions ``R`` its Lagrange multipliers; statically indeterminate for more than two
        planes, solved all the same), ``i_ff = R / k_i`` (``k_x s = 0`` at the centre).
        """
        m = self.modal
        k, tp, fg = np.asarray(m["k_modal"]), np.asarray(m["t_plane"]), np.asarray(
            m["f_gravity"])
        nm, nc = k.shape[0], tp.shape[0]
        kkt = np.block([[k, -tp.T], [tp, np.zeros((nc, nc))]])
        rhs = np.concatenate([-self.g_m_s2 * fg, np.zeros(nc)])
        sol = np.linalg.solve(kkt, rhs)
        ki = np.repeat([x.k_i_n_per_a for x in self.actuators], 2)
        return sol[:nm], sol[nm:] / ki

    def centre_of_mass_y(self, eta: np.ndarray) -> np.ndarray:
        """The centre of mass's ``y`` [m] from modal displacements (``f_g^T eta / m``)."""
        return np.asarray(eta) @ np.asarray(self.modal["f_gravity"]) / self.modal["mass_kg"]


def flex_drop_rotor(plant, gap_m: float, backup: BackupBearing, *, nonlinear: bool = True,
                    **kw) -> FlexDropRotor:
    """A :class:`FlexDropRotor` from a ROSS plant: each plane's pair from the plant's
    ``k_i``, ``k_x`` at gap ``gap_m`` (``Actuator.from_stiffness``; ``kw`` keys of
    :class:`Actuator` for the coil and amplifier, or of :class:`FlexDropRotor`)."""
    modal = ross_modal_matrices(plant)
    act_keys = {"f_sat_n", "coil_l_h", "coil_r_ohm", "amp_ka_v_a", "amp_v_max",
                "inductance_gap"}
    akw = {k: kw.pop(k) for k in list(kw) if k in act_keys}
    acts = [Actuator.from_stiffness(ki, kx, gap_m, **akw)
            for ki, kx in zip(modal["k_i"], modal["k_x"], strict=True)]
    return FlexDropRotor(modal, acts, backup, nonlinear=nonlinear, **kw)


@dataclass
class FlexContactModel:
    """The flexible rotor standing in for a ROSS plant's linear path (``touchdown =
    "contact"``; the runner's counterpart of :class:`~amblab.plants.drop.ContactModel`).

    Attributes
    ----------
    rotor : FlexDropRotor
    command_to_current : ndarray, shape (4, 4)
        ``i_cmd`` (A x, A y, B x, B y) from the plant's inputs ``i_xA, i_yA, i_xB, i_yB``
        (the identity: the plant's inputs are the coil control currents).
    weight_current_a : ndarray, shape (4,)
        Currents holding the weight with the bearing nodes centred
        (:meth:`FlexDropRotor.static_equilibrium`).
    eta0 : ndarray
        The levitated modal deflection the run starts from.
    outputs_from_rotor : ndarray, shape (4, 4)
        The plant's outputs ``x_A, y_A, x_B, y_B`` from the block's sensor outputs.
    spin_free : bool
    notes : list of str
    """

    rotor: FlexDropRotor
    command_to_current: np.ndarray
    weight_current_a: np.ndarray
    eta0: np.ndarray
    outputs_from_rotor: np.ndarray
    spin_free: bool
    notes: list = field(default_factory=list)

    def describe(self) -> dict:
        """JSON-able parameters (``meta["contact"]``; the keys of ``ContactModel``'s)."""
        r, c = self.rotor, self.rotor.backup
        a = r.actuators[0]
        return {"model": "flex_rotor (ROSS modal rotor, " + (
                    "nonlinear AMB pairs" if r.nonlinear else "linear AMB law k_i i + k_x x")
                + ", backup bearings at the AMB nodes)",
                "modes": int(len(r.modal["f_gravity"])),
                "actuator": {"gap_m": a.gap_m, "bias_a": a.bias_a, "k_i_n_per_a":
                             a.k_i_n_per_a, "k_x_n_per_m": a.k_x_n_per_m,
                             "saturation_force_n": a.f_sat_n, "coil_l_h": a.coil_l_h,
                             "coil_r_ohm": a.coil_r_ohm, "amp_gain_v_per_a": a.amp_ka_v_a,
                             "inductance": "gap" if a.inductance_gap else "constant",
                             "amp_voltage_v": a.amp_v_max,
                             "force": "nonlinear" if r.nonlinear else "linear"},
                "backup_bearing": {"clearance_m": c.clearance_m, "contact": c.law,
                                   "stiffness": c.k_c, "damping": c.d_c, "friction": c.mu,
                                   "friction_velocity_m_s": c.v_eps_m_s,
                                   "rotor_radius_m": c.r_rotor_m,
                                   "race_inertia_kg_m2": c.j_race_kg_m2,
                                   "race_viscous_n_m_s": c.race_visc_n_m_s,
                                   "race_coulomb_n_m": c.race_coulomb_n_m},
                "mass_kg": r.modal["mass_kg"], "ip_kg_m2": r.modal["ip_kg_m2"],
                "gravity_m_s2": r.g_m_s2, "spin": "free" if self.spin_free else "driven",
                "unbalance_kg_m": list(r.unbalance_kg_m),
                "unbalance_phase_rad": list(r.unbalance_phase_rad),
                "notes": list(self.notes)}


def flex_contact_model(plant, actuator: dict | None = None, backup: dict | None = None, *,
                       unbalance: tuple[complex, complex] = (0j, 0j)) -> FlexContactModel:
    """The flexible rotor of a ROSS plant with two bearings (:class:`FlexContactModel`).

    ``actuator`` / ``backup``: the validated ``[actuator]`` / ``[backup_bearing]`` values
    (:mod:`amblab.scenario.contact`); missing keys are assumed and said in ``notes``: gap 1
    mm (the bias ``i0 = k_x g0 / k_i``), coil 10 mH / 1 Ohm, a current loop of 2 kHz
    bandwidth, 150 V, no saturation; backup clearance half the gap, linear contact 1e8 N/m
    at damping ratio 0.2 on half the rotor's mass, ``mu = 0.1``, rotor radius 25 mm, race
    2e-4 kg m^2 with 2e-3 N m s and 0.02 N m drag. ``unbalance``: plane unbalances ``U
    e^(j phase)`` [kg m].
    """
    from ..errors import ScenarioError

    act, bb = dict(actuator or {}), dict(backup or {})
    modal = ross_modal_matrices(plant)
    if len(modal["labels"]) != 2:
        raise ScenarioError("limits.touchdown", "contact",
                            f"a ROSS plant with two bearings (this one has "
                            f"{len(modal['labels'])}: the drop table reads planes A, B)")
    notes = []
    gap = act.get("gap_m", 1e-3)
    if "gap_m" not in act:
        notes.append(f"gap {gap * 1e3:g} mm assumed (the plant declares none)")
    coil_l, coil_r = act.get("coil_l_h", 0.01), act.get("coil_r_ohm", 1.0)
    ka = act.get("amp_gain_v_per_a", 2 * np.pi * 2000.0 * coil_l - coil_r)
    acts = []
    for ki, kx in zip(modal["k_i"], modal["k_x"], strict=True):
        i0 = act.get("bias_a", kx * gap / ki)   # Schweitzer & Maslen (2009) Eq. 2.41
        acts.append(Actuator(gap_m=gap, bias_a=i0, k_mag_n_m2_a2=ki * gap**2 / (4 * i0),
                             f_sat_n=act.get("saturation_force_n", 0.0), coil_l_h=coil_l,
                             coil_r_ohm=coil_r, amp_ka_v_a=ka,
                             amp_v_max=act.get("amp_voltage_v", 150.0),
                             inductance_gap=act.get("inductance", "constant") == "gap"))
    cb = bb.get("clearance_m", 0.5 * gap)
    if not cb < gap:
        raise ScenarioError("backup_bearing.clearance_m", cb,
                            f"a backup clearance smaller than the magnetic gap {gap} m")
    law = bb.get("contact", "linear")
    kc = bb.get("stiffness", 1e8)
    if "damping" in bb:
        dc = bb["damping"]
    elif law == "linear":   # d_c = 2 zeta sqrt(k_c m) on half the rotor's mass
        dc = 2 * bb.get("damping_ratio", 0.2) * np.sqrt(kc * modal["mass_kg"] / 2)
    else:
        dc = 0.0
    back = BackupBearing(clearance_m=cb, k_c=kc, d_c=dc, law=law, mu=bb.get("friction", 0.1),
                         v_eps_m_s=bb.get("friction_velocity_m_s", 1e-2),
                         r_rotor_m=bb.get("rotor_radius_m", 0.025),
                         j_race_kg_m2=bb.get("race_inertia_kg_m2", 2e-4),
                         race_visc_n_m_s=bb.get("race_viscous_n_m_s", 2e-3),
                         race_coulomb_n_m=bb.get("race_coulomb_n_m", 0.02))
    free = bb.get("spin", "free") == "free"
    rot = FlexDropRotor(modal, acts, back, nonlinear=act.get("force", "nonlinear") ==
                        "nonlinear", g_m_s2=bb.get("gravity_m_s2", 9.81), spin_free=free,
                        unbalance_kg_m=[abs(u) for u in unbalance],
                        unbalance_phase_rad=[float(np.angle(u)) for u in unbalance])
    rot.params()  # the law checked
    eta0, i_ff = rot.static_equilibrium()
    notes += [f"coil {coil_l * 1e3:g} mH / {coil_r:g} Ohm, amplifier {ka:.4g} V/A (current "
              f"bandwidth (K_a + R)/L = {(ka + coil_r) / coil_l:.6g} rad/s)",
              "backup bearings at the AMB nodes; K, C of ROSS at standstill, the gyroscopic "
              "term at the rotor's speed",
              "the rotor starts levitated in its static deflection under gravity, the weight "
              "held by a constant current feed-forward (the linear plant has no gravity)"]
    return FlexContactModel(rot, np.eye(4), i_ff, eta0, np.eye(4), free, notes)
