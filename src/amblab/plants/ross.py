"""A rotor from ROSS (Rotordynamic Open Source Software) on active magnetic bearings.

:func:`plant_from_ross` (also ``Plant.from_ross``) turns a ``ross.Rotor`` into a lateral AMB
plant: the finite-element matrices of the rotor (``M``, ``K(Omega)``, ``C(Omega)``, the
gyroscopic ``G``; ROSS's equation ``M q'' + (C + Omega G) q' + K q = f``) are reduced to the
``modes`` lowest undamped modes of the rotor at standstill (mass-normalized, rigid-body modes
included), with

* AMB forces at the bearing nodes, ``f = k_i i + k_x x`` in x and y (force-current factor
  ``k_i`` [N/A], force-displacement factor ``k_x`` [N/m], the negative stiffness of the
  magnets): inputs ``i_x<bearing>``, ``i_y<bearing>`` [A];
* displacement sensors at the sensor nodes, outputs ``x<bearing>``, ``y<bearing>`` [m] (the
  sensor paired with a bearing takes its label: ``x_A``, ``y_A``, ...), and a bearing plane
  (:class:`~amblab.plants.planes.BearingPlane`) per pair with the radial ``clearance_m`` for
  the orbit figures and the ISO 14839-2 grade, and the rotor's mass (ISO 21940-11);
* the gyroscopic term ``Omega Phi^T G Phi`` (speed-dependent plant) and, if ROSS's bearings or
  seals are in the rotor, their stiffness and damping at the running speed.

Only the lateral degrees of freedom are kept: ROSS 1.x models have 4 per node
(``x, y, alpha, beta``), ROSS 2.x 6 (``x, y, z, alpha, beta, theta``), whose axial ``z`` and
torsional ``theta`` are dropped (their free modes are not levitated by radial bearings).

ROSS is an optional dependency: ``pip install "amblab[ross]"``. ROSS speeds are [rad/s];
amblab's are [Hz] (``Omega = 2 pi speed_hz``).
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable, Sequence
from string import ascii_uppercase

import control
import numpy as np
import scipy.linalg as sla

from .. import validate
from ..errors import ConfigError
from .base import Plant
from .planes import BearingPlane
from .ross_modes import DEFAULT_ACCURACY, DEFAULT_BAND_HZ, choose_modes, receptance_error

__all__ = ["plant_from_ross", "lateral_dofs", "RossModel", "ross_preset"]


def lateral_dofs(rotor) -> tuple[np.ndarray, int]:
    """Indices of the lateral DOFs ``x, y, alpha, beta`` of every node, and DOFs per node."""
    per = int(getattr(rotor, "number_dof", 4))
    if per == 4:
        local = [0, 1, 2, 3]
    elif per == 6:
        local = [0, 1, 3, 4]      # x, y, (z), alpha, beta, (theta)
    else:
        raise ConfigError("rotor.number_dof", per, "4 (ROSS 1.x) or 6 (ROSS 2.x) per node")
    nodes = int(rotor.ndof // per)
    return np.array([n * per + k for n in range(nodes) for k in local]), per


class RossModel:
    """The modal model of a ROSS rotor (what :func:`plant_from_ross` builds its plant from).

    Attributes
    ----------
    phi : ndarray (lateral dofs, modes)
        Mass-normalized mode shapes at standstill.
    omega_rad_s : ndarray (modes,)
        Their undamped natural frequencies [rad/s] (0 for rigid-body modes).
    """

    def __init__(self, rotor, modes: int) -> None:
        idx, per = lateral_dofs(rotor)
        self.rotor, self.idx, self.per = rotor, idx, per
        m = np.asarray(rotor.M(), float)[np.ix_(idx, idx)]
        k0 = self._k(0.0)
        n = idx.size
        if not 1 <= modes <= n:
            raise ConfigError("modes", modes, f"a number of modes in [1, {n}]")
        w2, phi = sla.eigh(k0, m)     # K phi = w^2 M phi, phi^T M phi = I
        self.m = m
        order = np.argsort(w2)[:modes]
        self.phi = phi[:, order]
        self.omega_rad_s = np.sqrt(np.clip(w2[order], 0.0, None))
        self.g = np.asarray(rotor.G(), float)[np.ix_(idx, idx)]

    def truncate(self, modes: int) -> None:
        """Keep the ``modes`` lowest modes only."""
        self.phi, self.omega_rad_s = self.phi[:, :modes], self.omega_rad_s[:modes]

    def _k(self, omega: float) -> np.ndarray:
        return np.asarray(self.rotor.K(omega), float)[np.ix_(self.idx, self.idx)]

    def _c(self, omega: float) -> np.ndarray:
        return np.asarray(self.rotor.C(omega), float)[np.ix_(self.idx, self.idx)]

    def dof(self, node: int, direction: str) -> int:
        """Row of ``x`` or ``y`` of a node among the lateral DOFs."""
        return 4 * int(node) + {"x": 0, "y": 1}[direction]

    def reduced(self, omega: float, k_extra: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Modal stiffness and damping at speed ``omega`` [rad/s] (``k_extra``: AMB's)."""
        p = self.phi
        k = p.T @ (self._k(omega) + k_extra) @ p
        c = p.T @ (self._c(omega) + omega * self.g) @ p
        return k, c


def _nodes(rotor, nodes, name: str) -> list[int]:
    n_nodes = int(rotor.ndof // int(getattr(rotor, "number_dof", 4)))
    if isinstance(nodes, str | bytes) or not isinstance(nodes, Iterable):
        raise ConfigError(name, nodes, "a list of node numbers of the rotor")
    nodes = list(nodes)
    if not all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in nodes):
        raise ConfigError(name, nodes, f"integer node numbers of the rotor in [0, {n_nodes - 1}]")
    out = [int(v) for v in nodes]
    if not out or any(v < 0 or v >= n_nodes for v in out):
        raise ConfigError(name, list(nodes), f"node numbers of the rotor in [0, {n_nodes - 1}]")
    return out


def plant_from_ross(rotor, bearing_nodes: Sequence[int], sensor_nodes: Sequence[int] | None
                    = None, modes: int | None = None, *, k_i: float | Sequence[float] = 1.0,
                    k_x: float | Sequence[float] = 0.0, clearance_m: float | None = None,
                    zeta: float = 0.0, name: str = "ross rotor",
                    accuracy: float = DEFAULT_ACCURACY,
                    band_hz: float = DEFAULT_BAND_HZ) -> Plant:
    """A lateral AMB plant from a ROSS rotor (see the module docstring).

    Parameters
    ----------
    rotor : ross.Rotor
        The rotor (shaft, disks; ROSS bearing or seal elements, if any, stay in the model).
    bearing_nodes : sequence of int
        Nodes of the magnetic bearings (labelled A, B, ... in this order).
    sensor_nodes : sequence of int, optional
        Node of each bearing's displacement sensor (default: the bearing nodes, collocated).
    modes : int, optional
        Number of modes kept (the lowest, rigid-body modes included). Default: the fewest
        whose receptance from the bearings to the sensors is within ``accuracy`` of the full
        lateral model's up to ``band_hz`` (:mod:`amblab.plants.ross_modes`).
    k_i : float or sequence of float
        Force-current factor of each bearing [N/A].
    k_x : float or sequence of float
        Force-displacement factor of each bearing [N/m] (>= 0: the negative stiffness).
    clearance_m : float, optional
        Radial clearance at the sensors [m] (drawn on the orbits).
    zeta : float
        Modal damping ratio added to the flexible modes (ROSS shafts have none) [-].
    name : str
        Plant name.
    accuracy : float
        Relative receptance error allowed when ``modes`` is not given [-] (default 0.01).
    band_hz : float
        Band of that accuracy [Hz] (default 1000).

    Returns
    -------
    Plant
        Inputs ``i_x<b>``, ``i_y<b>`` [A] (and input-equivalent disturbances ``d_i_x<b>``...),
        outputs ``x_<b>``, ``y_<b>`` [m] in the order x_A, y_A, x_B, y_B, ...; speed-dependent
        when the rotor has gyroscopic terms. ``plant.ross_model`` holds the modal model,
        ``plant.ross_model.receptance_error`` its error over ``band_hz`` (as above);
        ``plant.plane_force_inputs`` the force inputs of each bearing plane (``(x input,
        y input, A per N)``).
    """
    bearings, sensors, ki, kx = _amb_layout(rotor, bearing_nodes, sensor_nodes, k_i, k_x)
    zeta = validate.number(zeta, "zeta", lo=0.0, hi=10.0)  # modal damping ratio
    if clearance_m is not None:
        clearance_m = validate.number(clearance_m, "clearance_m", lo=0.0, lo_open=True,
                                      hi=1.0, unit="m")
    n_lat = lateral_dofs(rotor)[0].size
    model = RossModel(rotor, n_lat if modes is None else
                      validate.number(modes, "modes", lo=1, integer=True))
    b_f, k_amb, c_s = _amb_matrices(model, bearings, sensors, ki, kx)
    accuracy = validate.number(accuracy, "accuracy", lo=0.0, lo_open=True)
    band_hz = validate.number(band_hz, "band_hz", lo=0.0, lo_open=True, unit="Hz")
    k_full = model._k(0.0) + k_amb
    if modes is None:  # the fewest modes within the stated accuracy (ross_modes.py)
        n_keep, _ = choose_modes(model.m, k_full, model.phi, model.omega_rad_s, b_f, c_s,
                                 accuracy, band_hz)
        model.truncate(n_keep)
    model.receptance_error = receptance_error(model.m, k_full, model.phi, b_f, c_s, band_hz)
    model.band_hz = band_hz
    system = _modal_system(model, b_f, k_amb, c_s, zeta)
    plant = _ross_plant(rotor, model, system, bearings, sensors, clearance_m, name)
    plant.ross_amb = {"k_i": ki, "k_x": kx, "zeta": zeta}   # the contact model's (flex_drop)
    # a force F [N] at a bearing plane is the input-equivalent current F / k_i there (the
    # unbalance response, amblab.analysis.unbalance): plane -> (x input, y input, A per N)
    plant.plane_force_inputs = {pl.name: (f"d_i_x{pl.name}", f"d_i_y{pl.name}", 1.0 / k)
                                for pl, k in zip(plant.bearing_planes, ki, strict=True)}
    return plant


def _amb_layout(rotor, bearing_nodes, sensor_nodes, k_i, k_x
                ) -> tuple[list[int], list[int], np.ndarray, np.ndarray]:
    """The bearing and sensor nodes and the bearings' factors, checked.

    Parameters
    ----------
    rotor : ross.Rotor
    bearing_nodes, sensor_nodes : sequence of int (``sensor_nodes`` may be None)
        As :func:`plant_from_ross` takes them.
    k_i, k_x : float or sequence of float
        Force-current [N/A] and force-displacement [N/m] factors, one or one per bearing.

    Returns
    -------
    bearings, sensors : list of int
    ki, kx : ndarray, shape (bearings,)

    Raises
    ------
    ConfigError
        Bad nodes, not one sensor per bearing, zero or non-finite ``k_i``, negative or
        non-finite ``k_x``.
    """
    bearings = _nodes(rotor, bearing_nodes, "bearing_nodes")
    sensors = _nodes(rotor, bearings if sensor_nodes is None else sensor_nodes, "sensor_nodes")
    if len(sensors) != len(bearings):
        raise ConfigError("sensor_nodes", list(sensors), f"{len(bearings)} nodes, one per bearing")
    nb = len(bearings)
    ki = validate.one_or_each(k_i, nb, "k_i", "bearing")
    kx = validate.one_or_each(k_x, nb, "k_x", "bearing")
    if not (np.all(np.isfinite(ki)) and np.all(ki != 0)):
        raise ConfigError("k_i", k_i, "non-zero finite force-current factors [N/A]")
    if not (np.all(np.isfinite(kx)) and np.all(kx >= 0)):
        raise ConfigError("k_x", k_x, "finite force-displacement factors >= 0 [N/m]")
    return bearings, sensors, ki, kx


def _amb_matrices(model: RossModel, bearings: list[int], sensors: list[int], ki: np.ndarray,
                  kx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The AMB forces and the sensors on the lateral DOFs.

    ``f = k_i i + k_x x`` at each bearing node in x and y; a sensor reads its node's x or y.

    Parameters
    ----------
    model : RossModel
    bearings, sensors : list of int
        Nodes, one sensor per bearing.
    ki, kx : ndarray
        Force-current [N/A] and force-displacement [N/m] factors per bearing.

    Returns
    -------
    b_f : ndarray, shape (lateral dofs, 2 bearings)
        Force per unit current [N/A] (inputs x_A, y_A, x_B, ...).
    k_amb : ndarray, shape (lateral dofs, lateral dofs)
        The magnets' negative stiffness [N/m].
    c_s : ndarray, shape (2 bearings, lateral dofs)
        Sensor selection.
    """
    nl, nb = model.idx.size, len(bearings)
    b_f = np.zeros((nl, 2 * nb))       # force at the bearing DOFs per unit current
    k_amb = np.zeros((nl, nl))
    c_s = np.zeros((2 * nb, nl))
    for j, (nb_, ns_) in enumerate(zip(bearings, sensors, strict=True)):
        for k, axis in enumerate("xy"):
            r = model.dof(nb_, axis)
            b_f[r, 2 * j + k] = ki[j]
            k_amb[r, r] -= kx[j]       # f = k_x x: a negative stiffness
            c_s[2 * j + k, model.dof(ns_, axis)] = 1.0
    return b_f, k_amb, c_s


def _modal_system(model: RossModel, b_f: np.ndarray, k_amb: np.ndarray, c_s: np.ndarray,
                  zeta: float):
    """The plant's state space at a speed, from the (truncated) modal model.

    Parameters
    ----------
    model : RossModel
    b_f, k_amb, c_s : ndarray
        From :func:`_amb_matrices`.
    zeta : float
        Modal damping ratio of the flexible modes [-].

    Returns
    -------
    callable
        ``system(speed_hz) -> control.StateSpace``, states ``[q, q']`` (modal), inputs the
        currents then the input-equivalent disturbances.
    """
    p = model.phi
    bm, cm = p.T @ b_f, c_s @ p
    nm = p.shape[1]
    nb2 = c_s.shape[0]  # 2 per bearing
    damp = np.diag(2.0 * zeta * model.omega_rad_s)

    def system(speed_hz: float) -> control.StateSpace:
        km, cmod = model.reduced(2 * np.pi * float(speed_hz), k_amb)
        a = np.block([[np.zeros((nm, nm)), np.eye(nm)], [-km, -(cmod + damp)]])
        bb = np.vstack([np.zeros((nm, nb2)), bm])
        b2 = np.hstack([bb, bb])          # control inputs, then input-equivalent disturbances
        cc = np.hstack([cm, np.zeros((nb2, nm))])
        return control.ss(a, b2, cc, np.zeros((nb2, 2 * nb2)), 0)

    return system


def _ross_plant(rotor, model: RossModel, system, bearings: list[int], sensors: list[int],
                clearance_m: float | None, name: str) -> Plant:
    """The :class:`Plant` of :func:`plant_from_ross`: names, planes, speed dependence.

    Parameters
    ----------
    rotor : ross.Rotor
    model : RossModel
        Kept as ``plant.ross_model``.
    system : callable
        From :func:`_modal_system`.
    bearings, sensors : list of int
        Nodes (labelled A, B, ...).
    clearance_m : float or None
        Radial clearance [m].
    name : str

    Returns
    -------
    Plant
    """
    nb = len(bearings)
    labels = [ascii_uppercase[j] if j < 26 else f"B{j}" for j in range(nb)]
    gyro = bool(np.any(model.g != 0.0))
    speed_dependent_bearings = _speed_dependent(rotor)
    inputs = [f"i_{axis}{lab}" for lab in labels for axis in "xy"]
    outputs = [f"{axis}_{lab}" for lab in labels for axis in "xy"]
    planes = [BearingPlane(lab, f"x_{lab}", f"y_{lab}", clearance_m=clearance_m)
              for lab in labels]
    dependent = gyro or speed_dependent_bearings
    plant = Plant(name, outputs, ["m"] * 2 * nb, inputs, ["A"] * 2 * nb, 2 * nb,
                  [f"d_{n}" for n in inputs], dependent,
                  system if dependent else system(0.0), disturbance_units=["A"] * 2 * nb,
                  bearing_planes=planes, rotor_mass_kg=_rotor_mass(rotor))
    plant.ross_model = model
    plant.ross_nodes = {"bearings": dict(zip(labels, bearings, strict=True)),
                        "sensors": dict(zip(labels, sensors, strict=True))}
    return plant


def _rotor_mass(rotor) -> float | None:
    """The rotor's mass [kg] (ROSS's ``rotor.m``), for the ISO 21940-11 grade."""
    m = getattr(rotor, "m", None)
    return float(m) if isinstance(m, int | float) and m > 0 else None


def _speed_dependent(rotor) -> bool:
    """True if ROSS's stiffness or damping changes between standstill and speed."""
    k0, k1 = np.asarray(rotor.K(0.0)), np.asarray(rotor.K(1e3))
    c0, c1 = np.asarray(rotor.C(0.0)), np.asarray(rotor.C(1e3))
    return not (np.allclose(k0, k1) and np.allclose(c0, c1))


_PRESET_KEYS = {"preset", "elements", "element_length_m", "diameter_m", "rho_kg_m3", "e_pa",
                "g_pa", "disk", "bearing_nodes", "sensor_nodes", "modes", "k_i", "k_x",
                "clearance_m", "zeta"}


def ross_preset(table: dict) -> Plant:
    """``[plant] preset = "ross"``: a uniform steel shaft with disks, built in ROSS, on AMBs.

    Keys: ``elements`` (shaft elements), ``element_length_m``, ``diameter_m`` (solid shaft),
    ``rho_kg_m3``, ``e_pa``, ``g_pa`` (material, default steel 7810 kg/m3, 211 GPa, 81.2 GPa),
    ``[[plant.disk]]`` tables (``node``, ``width_m``, ``inner_diameter_m``,
    ``outer_diameter_m``), and the keys of :func:`plant_from_ross` (``bearing_nodes``,
    ``sensor_nodes``, ``modes``, ``k_i``, ``k_x``, ``clearance_m``, ``zeta``).
    """
    from ..errors import ScenarioError

    extra = sorted(set(table) - _PRESET_KEYS)
    if extra:
        raise ScenarioError(f"plant.{extra[0]}", table[extra[0]], f"one of {sorted(_PRESET_KEYS)}")

    def num(key, default=None, positive=True):
        v = table.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or (
                positive and v <= 0):
            raise ScenarioError(f"plant.{key}", v, "a number > 0" if positive else "a number")
        return float(v)

    try:
        import ross as rs
    except ImportError as exc:
        raise ScenarioError("plant.preset", "ross",
                            'ROSS installed: pip install "amblab[ross]"') from exc
    n_el = validate.number(table.get("elements"), "plant.elements", lo=1, hi=1000,
                           integer=True, error=ScenarioError)
    steel = rs.Material(name="amblab_shaft", rho=num("rho_kg_m3", 7810.0),
                        E=num("e_pa", 211e9), G_s=num("g_pa", 81.2e9))
    shaft = [rs.ShaftElement(num("element_length_m"), idl=0.0, odl=num("diameter_m"),
                             material=steel, shear_effects=True, rotary_inertia=True,
                             gyroscopic=True) for _ in range(n_el)]
    disks = []
    disk_tables = table.get("disk", [])
    if not isinstance(disk_tables, list) or len(disk_tables) > n_el + 1:
        raise ScenarioError("plant.disk", disk_tables,
                            f"a list of [[plant.disk]] tables (at most {n_el + 1})")
    for i, d in enumerate(disk_tables):
        f = f"plant.disk[{i}]"
        if not isinstance(d, dict) or not {"node", "width_m", "outer_diameter_m"} <= set(d):
            raise ScenarioError(f, d, "a table with node, width_m, outer_diameter_m")
        extra_d = sorted(set(d) - {"node", "width_m", "inner_diameter_m", "outer_diameter_m"})
        if extra_d:
            raise ScenarioError(f"{f}.{extra_d[0]}", d[extra_d[0]],
                                "one of node, width_m, inner_diameter_m, outer_diameter_m")
        node = validate.number(d["node"], f"{f}.node", lo=0, hi=n_el, integer=True,
                               error=ScenarioError)
        width = validate.number(d["width_m"], f"{f}.width_m", lo=0.0, lo_open=True,
                                hi=100.0, unit="m", error=ScenarioError)
        i_d = validate.number(d.get("inner_diameter_m", num("diameter_m")),
                              f"{f}.inner_diameter_m", lo=0.0, hi=100.0, unit="m",
                              error=ScenarioError)
        o_d = validate.number(d["outer_diameter_m"], f"{f}.outer_diameter_m", lo=i_d,
                              lo_open=True, hi=100.0, unit="m", error=ScenarioError)
        disks.append(rs.DiskElement.from_geometry(n=node, material=steel, width=width,
                                                  i_d=i_d, o_d=o_d))
    rotor = rs.Rotor(shaft, disks, [])
    kw = {k: table[k] for k in ("k_i", "k_x", "clearance_m", "zeta") if k in table}
    modes = table.get("modes")  # default: the fewest within plant_from_ross's accuracy
    if modes is not None:
        modes = validate.number(modes, "plant.modes", lo=1, hi=4 * (n_el + 1), integer=True,
                                error=ScenarioError)
    try:
        return plant_from_ross(rotor, table.get("bearing_nodes", [0, n_el]),
                               table.get("sensor_nodes"), modes, name="ross rotor", **kw)
    except ConfigError as exc:
        raise ScenarioError(f"plant.{exc.field}", exc.value, exc.allowed) from None


def _from_ross(cls, rotor, bearing_nodes: Sequence[int],
               sensor_nodes: Sequence[int] | None = None, modes: int | None = None, *,
               k_i: float | Sequence[float] = 1.0, k_x: float | Sequence[float] = 0.0,
               clearance_m: float | None = None, zeta: float = 0.0, name: str = "ross rotor",
               accuracy: float = DEFAULT_ACCURACY, band_hz: float = DEFAULT_BAND_HZ) -> Plant:
    return plant_from_ross(rotor, bearing_nodes, sensor_nodes, modes, k_i=k_i, k_x=k_x,
                           clearance_m=clearance_m, zeta=zeta, name=name, accuracy=accuracy,
                           band_hz=band_hz)


_from_ross.__doc__ = plant_from_ross.__doc__


# the constructor lives here, beside the bridge (base.py does not import ROSS code); the
# plants package imports this module, so every Plant has it
Plant.from_ross = classmethod(_from_ross)
