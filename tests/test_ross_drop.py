"""A ROSS (flexible) rotor in contact: the ``flex_rotor`` block against outside references.

ROSS builds the rotor of the ross-amb-rotor example (0.8 m, 40 mm steel shaft in 8 elements,
a 200 mm disk at mid-span, 19.6 kg), reduced to its 8 lowest lateral modes by
``Plant.from_ross`` (AMBs at nodes 1 and 7, ``k_i = 100 N/A``, ``k_x = 2e5 N/m``). The
block, with no contact, must equal the plant's own state space (python-control's ZOH); its
centre of mass falls as ``-g t^2 / 2`` and its bearing planes reach the backup clearance in
``sqrt(2 c_b / g)``; one bounce without damping or friction returns the energy; with a stiff
shaft and its rigid-body modes only it is the rigid ``nl_rotor``.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from amblab.plants import Plant
from amblab.plants.drop import Actuator, BackupBearing, DropRotor
from amblab.plants.flex_drop import FlexDropRotor, flex_drop_rotor, ross_modal_matrices
from amblab.sim import LoopBuilder, simulate
from amblab.sim.blocks.flex_rotor import output_spans
from amblab.sim.simulate import initial_state

G = 9.81
CB = 2.5e-4
DT = 1e-4


def _rotor(e_pa: float = 211e9):
    import ross as rs

    steel = rs.Material(name="Steel", rho=7810, E=e_pa, G_s=e_pa / 2.6)
    shaft = [rs.ShaftElement(0.1, idl=0.0, odl=0.04, material=steel, shear_effects=True,
                             rotary_inertia=True, gyroscopic=True) for _ in range(8)]
    disks = [rs.DiskElement.from_geometry(n=4, material=steel, width=0.05, i_d=0.04, o_d=0.2)]
    return rs.Rotor(shaft, disks, [])


@pytest.fixture(scope="module")
def plant():
    return Plant.from_ross(_rotor(), [1, 7], modes=8, k_i=100.0, k_x=2e5, clearance_m=CB,
                           zeta=0.005)


def _backup(**kw) -> BackupBearing:
    return BackupBearing(**{"clearance_m": CB, "k_c": 1e7, "mu": 0.0, **kw})


def _run(rot, n, substeps=10, initial=None, speed_hz=0.0, u=None, state=None):
    b = LoopBuilder(DT)
    b.signal("u", 5)
    b.flex_rotor("R", rot.params(), u="u", y="y", substeps=substeps, initial=initial)
    prog = b.build()
    st = initial_state(prog) if state is None else state
    exo = np.zeros((n, 5)) if u is None else u
    out = simulate(prog, n, exo={"u": exo}, speed_hz=speed_hz, state=st)
    a = prog.state_slices["R"][0][0]
    return out["y"], st.state[a:]


def _modal_state(rot, x):
    nm = len(rot.modal["f_gravity"])
    return x[:nm], x[nm:2 * nm]


def test_small_signal_response_equals_the_ross_plant(plant):
    """No contact, no gravity, linear law, 60 Hz held: the block's sensors against the
    plant's own StateSpace (gyroscopic term at 60 Hz) discretized by python-control."""
    rot = flex_drop_rotor(plant, 5e-4, _backup(), nonlinear=False, g_m_s2=0.0)
    n = 200
    u = np.zeros((n, 5))
    u[:, :4] = 1e-3 * np.random.default_rng(1).standard_normal((n, 4))
    u[:, 4] = 1.0
    y, _ = _run(rot, n, u=u, speed_hz=60.0)
    sd = control.sample_system(plant.statespace(60.0)[:, :4], DT, method="zoh")
    ref = control.forced_response(sd, T=np.arange(n) * DT, U=u[:, :4].T).outputs.T
    assert np.max(np.abs(ref)) > 1e-6
    assert np.max(np.abs(y[:, 4:8] - ref)) <= 1e-6 * np.max(np.abs(ref))


def test_centre_of_mass_falls_freely_and_the_planes_reach_the_clearance(plant):
    """Unpowered from the levitated deflection with its bending excited a little: the
    centre of mass falls as -g t^2/2 (internal forces do not move it) and the planes reach
    c_b in sqrt(2 c_b / g) within 1e-3."""
    rot = flex_drop_rotor(plant, 5e-4, _backup(), nonlinear=False)
    eta0, _ = rot.static_equilibrium()
    eta0 = 0.01 * eta0   # 1 % of the levitated bending: excited a little
    eta0 -= rot.modal["f_gravity"] * rot.centre_of_mass_y(eta0) / rot.modal["mass_kg"]
    n = 60                # 6 ms, before the contact (7.1 ms)
    y, x = _run(rot, n, initial={"eta": eta0})
    eta, _ = _modal_state(rot, x)
    t_n = n * DT
    y_cm = rot.centre_of_mass_y(eta)
    # to 1e-7 of the fall (measured 5.1e-9: how well the eigensolver's rigid-body modes
    # hold the unit translation r_y, the same undeformed)
    assert abs(y_cm - (rot.centre_of_mass_y(eta0) - G * t_n**2 / 2)) <= 1e-7 * G * t_n**2 / 2
    y, _ = _run(rot, 100, initial={"eta": eta0})
    ya = y[:, 1]
    k = int(np.argmax(ya < -CB))
    t = np.arange(len(ya)) * DT
    c = np.polyfit(t[k - 3:k], ya[k - 3:k], 2)
    c[-1] += CB
    r = np.roots(c).real
    t_c = r[np.argmin(np.abs(r - t[k - 1]))]
    assert abs(t_c / math.sqrt(2 * CB / G) - 1) <= 1e-3


def test_one_bounce_without_damping_or_friction_returns_the_energy():
    """Modal damping 0, contact damping 0, mu 0, no spin: dropped from rest at the centre,
    after one bounce the rotor's energy (kinetic + strain + gravity, by the modal state) is
    back to its start (0) to 1e-6 of m g c_b."""
    plant = Plant.from_ross(_rotor(), [1, 7], modes=8, k_i=100.0, k_x=2e5, zeta=0.0)
    rot = flex_drop_rotor(plant, 5e-4, _backup(), nonlinear=False)
    assert np.all(rot.modal["c_modal"] == 0.0)
    n = 160               # fall 7.1 ms, contact ~1 ms, out of contact again by 16 ms
    y, x = _run(rot, n, substeps=20)
    a, c = output_spans(2)["penetration"]
    pen = y[:, a:c]
    assert np.any(pen > 0) and np.all(pen[-10:] <= 0)   # one bounce, out of contact at the end
    eta, v = _modal_state(rot, x)
    k = rot.modal["k_modal"]
    e = 0.5 * v @ v + 0.5 * eta @ k @ eta + G * rot.modal["f_gravity"] @ eta
    assert abs(e) <= 1e-6 * rot.modal["mass_kg"] * G * CB


def test_a_stiff_shaft_on_its_rigid_modes_is_the_rigid_nl_rotor():
    """A 1000 x stiffer shaft, its 4 rigid-body modes kept, nonlinear pairs unpowered, 100 Hz
    spin held, unbalance, friction, a spinning race: the plane displacements of flex_rotor
    equal nl_rotor's (mass, I_t about the centre of mass from ROSS's M, I_p ROSS's) through
    the drop and the first bounces, to 1e-6 of c_b."""
    rotor = _rotor(211e12)
    plant = Plant.from_ross(rotor, [1, 7], modes=4, k_i=100.0, k_x=2e5)
    modal = ross_modal_matrices(plant)
    model = plant.ross_model
    idx = np.arange(model.m.shape[0])
    z = np.repeat(np.asarray(rotor.nodes_pos, float), 4)
    r_y = (idx % 4 == 1).astype(float)
    m = float(r_y @ model.m @ r_y)
    z_cm = float(r_y @ model.m @ (r_y * z)) / m
    # the rigid rotation x = (z - z_cm) theta with its slope DOF: the sign that K leaves at rest
    cands = [(idx % 4 == 0) * (z - z_cm) + s * (idx % 4 == 3) for s in (1.0, -1.0)]
    rot_x = min(cands, key=lambda c: np.linalg.norm(model._k(0.0) @ c))
    assert np.linalg.norm(model._k(0.0) @ rot_x) <= 1e-6 * np.linalg.norm(model._k(0.0))
    i_t = float(rot_x @ model.m @ rot_x)
    za = float(rotor.nodes_pos[1]) - z_cm
    zb = float(rotor.nodes_pos[7]) - z_cm
    act = Actuator.from_stiffness(100.0, 2e5, 5e-4, f_sat_n=200.0)
    back = _backup(d_c=300.0, mu=0.2, r_rotor_m=0.02, j_race_kg_m2=1e-5,
                   race_visc_n_m_s=1e-4, race_coulomb_n_m=1e-3)
    modal["k_modal"] = np.zeros((4, 4))       # the rigid modes' round-off stiffness off
    flex = FlexDropRotor(modal, [act, act], back, unbalance_kg_m=[2e-5, 1e-5],
                         unbalance_phase_rad=[0.0, 1.0])
    rigid = DropRotor(m_kg=m, it_kg_m2=i_t, ip_kg_m2=float(rotor.Ip), z_a_m=za, z_b_m=zb,
                      actuator=act, backup=back, unbalance_kg_m=(2e-5, 1e-5),
                      unbalance_a_phase_rad=0.0, unbalance_b_phase_rad=1.0)
    n = 250
    yf, _ = _run(flex, n, speed_hz=100.0)
    b = LoopBuilder(DT)
    b.signal("u", 5)
    b.nl_rotor("R", rigid.params(), u="u", y="y", substeps=10)
    yr = simulate(b.build(), n, exo={"u": np.zeros((n, 5))}, speed_hz=100.0)["y"]
    assert np.max(yr[:, 8:10]) > 10.0     # in contact
    assert np.max(np.abs(yf[:, 0:4] - yr[:, 0:4])) <= 1e-6 * CB


@pytest.fixture(scope="module")
def drop_run(example_run):
    return example_run("ross-rotor-drop")


def test_the_ross_rotor_drop_comes_to_rest_carrying_its_weight(drop_run):
    """The built-in ross-rotor-drop: after the trip the rotor rubs in its backup bearings;
    over the last 0.2 s the vertical parts of the two planes' normal forces carry its weight
    (m g = 192.6 N, ROSS's rotor mass 19.6287 kg; the friction's vertical part, mu N sin of
    the ~6 degree contact angle, is under 1 %), shared equally by the symmetric rotor's
    planes (the lever rule)."""
    _, res = drop_run
    c = res.meta["contact"]
    assert c["model"].startswith("flex_rotor") and c["modes"] == 8
    t = np.asarray(res.time_s)
    late = t >= t[-1] - 0.2
    n = np.asarray(res.signals["contact_force"])[late]
    p = np.asarray(res.signals["plane_displacement"])[late]
    weight = c["mass_kg"] * G
    assert weight == pytest.approx(19.6287 * G, rel=1e-4)
    up = [np.mean(n[:, k] * -p[:, 2 * k + 1] / np.hypot(p[:, 2 * k], p[:, 2 * k + 1]))
          for k in range(2)]
    assert sum(up) == pytest.approx(weight, rel=0.01)
    assert up[0] == pytest.approx(up[1], rel=0.02)
    drop = res.tables["drop"]
    assert drop["max_error_estimate_m"] < 1e-9
    assert "flex_rotor" in drop["certificate_covers"]
    assert drop["spin_hz"]["last"] < drop["spin_hz"]["first"] == 90.0   # spin-down


def test_the_linear_law_contact_loop_certifies_as_the_ross_plants_loop():
    """ross-rotor-drop with ``[actuator] force = "linear"``: the contact loop's linearization
    (flex_rotor with active = 0, RK4) is the ROSS plant's loop, so its certificate equals the
    spectral radius of the same PID on the linear plant (exact ZOH) to 1e-6; with the
    nonlinear pairs the 2 kHz current loop moves it (a different loop: not equal)."""
    import tomllib

    from amblab.runner import build_loop
    from amblab.scenario import example_text, scenario_from_dict
    from amblab.sim.certify import certify

    d = tomllib.loads(example_text("ross-rotor-drop"))
    d["simulation"]["duration_s"] = 0.2
    d["analysis"] = {"orders": [1], "signals": ["y"]}
    lin = tomllib.loads(example_text("ross-rotor-drop"))
    for k in ("limits", "event", "actuator", "backup_bearing"):
        lin.pop(k)
    lin["simulation"].pop("substeps")
    lin["simulation"]["duration_s"] = 0.2
    lin["analysis"] = d["analysis"]
    rho_plant = float(np.max(certify(build_loop(scenario_from_dict(lin),
                                                stability_report=False).program,
                                     [90.0]).spectral_radius))
    d["actuator"]["force"] = "linear"
    loop = build_loop(scenario_from_dict(d), stability_report=False).analysed()
    rho = float(np.max(certify(loop.program, [90.0]).spectral_radius))
    assert rho == pytest.approx(rho_plant, abs=1e-6)
    d["actuator"]["force"] = "nonlinear"
    loop = build_loop(scenario_from_dict(d), stability_report=False).analysed()
    rho_nl = float(np.max(certify(loop.program, [90.0]).spectral_radius))
    assert rho_nl < 1 and abs(rho_nl - rho_plant) > 1e-6


@pytest.mark.parametrize("change, field, words", [
    ({"disturbance": [{"type": "unbalance", "kind": "force", "amplitude": 1e-7,
                       "channels": ["d_i_xA", "d_i_yB"]}]}, "disturbance[0]", "d_i_xB"),
    ({"actuator": {"gap_m": 2e-4}}, "backup_bearing.clearance_m", "smaller than the magnetic"),
])
def test_a_ross_contact_scenario_is_refused_naming_the_field(change, field, words):
    import tomllib

    from amblab.errors import ScenarioError
    from amblab.runner import build_loop
    from amblab.scenario import example_text, scenario_from_dict

    d = tomllib.loads(example_text("ross-rotor-drop"))
    d.update(change)
    with pytest.raises(ScenarioError) as exc:
        build_loop(scenario_from_dict(d), stability_report=False)
    assert exc.value.field == field and words in str(exc.value)
