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

__all__ = ["FlexDropRotor", "flex_drop_rotor", "ross_modal_matrices"]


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
