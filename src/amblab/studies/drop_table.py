"""The drop report of a scenario run with ``[limits] touchdown = "contact"`` (issue 25).

Registered as post-run table ``drop`` (:data:`amblab.analysis.tables.TABLES`, loaded by name
through ``TABLE_MODULES``; the runner adds it to every contact run): per bearing plane
:func:`amblab.analysis.drop.plane_report` of the recorded drop signals (peak contact force,
penetration and radius, contact fraction, whirl, race speed, dissipated energy), what each
verdict checks (:data:`amblab.analysis.drop.CHECKS`), the run's largest RK4 error estimate,
the faults and what the certificate covers. Its figures (``TABLE_FIGURES["drop"]``):
``drop_orbit.png``, ``drop_contact.png``, ``drop_whirl.png`` (:mod:`amblab.plots.drop`).
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.drop import CHECKS, plane_report
from ..analysis.tables import TABLE_FIGURES, TABLE_TEXT, TABLES
from ..plots.drop import SIZES, contact_figure, orbit_figure, whirl_figure

__all__ = ["drop_table", "drop_jobs", "drop_signals", "format_drop", "WINDOW_S"]

#: whirl analysis window [s]
WINDOW_S = 20e-3


def drop_signals(results) -> dict:
    """The recorded drop signals by the names of :data:`amblab.sim.blocks.nl_rotor.OUTPUTS`
    (and ``t_s``), what :mod:`amblab.analysis.drop` and :mod:`amblab.plots.drop` read."""
    s = {k: np.asarray(results.signals[k]) for k in (
        "plane_displacement", "contact_force", "penetration", "friction_power", "race_speed",
        "spin_speed", "dissipated_energy", "integration_error")}
    out = {"t_s": np.asarray(results.time_s), "spin_hz": s["spin_speed"][:, 0],
           "err_m": s["integration_error"][:, 0]}
    for k, p in enumerate(("a", "b")):
        out[f"x_{p}"] = s["plane_displacement"][:, 2 * k]
        out[f"y_{p}"] = s["plane_displacement"][:, 2 * k + 1]
        out[f"contact_{p}_n"] = s["contact_force"][:, k]
        out[f"penetration_{p}_m"] = s["penetration"][:, k]
        out[f"friction_{p}_w"] = s["friction_power"][:, k]
        out[f"race_{p}_hz"] = s["race_speed"][:, k]
        out[f"dissipated_{p}_j"] = s["dissipated_energy"][:, k]
    return out


def _trip_s(results) -> float:
    evs = results.meta.get("limits", {}).get("events", [])
    return min((float(e["t_s"]) for e in evs), default=math.inf)


def _tracks(results, sig: dict, c: dict) -> dict:
    out = {}
    for p in ("a", "b"):
        rep = plane_report(sig, p, _trip_s(results), c["backup_bearing"]["clearance_m"],
                           c["backup_bearing"]["rotor_radius_m"], WINDOW_S,
                           c["actuator"]["gap_m"])
        out[p] = rep
    return out


def drop_table(results) -> dict:
    """The drop report of a contact run (JSON-able; see the module docstring)."""
    c = results.meta.get("contact")
    if c is None or "contact_force" not in results.signals:
        return {"note": "not a touchdown = 'contact' run with its drop signals recorded"}
    sig = drop_signals(results)
    planes = {}
    for p, rep in _tracks(results, sig, c).items():
        rep.pop("whirl")
        planes[p.upper()] = rep
    t_trip = _trip_s(results)
    return {
        "planes": planes, "checks": CHECKS,
        "events": results.meta.get("limits", {}).get("events", []),
        "t_first_fault_s": t_trip if math.isfinite(t_trip) else None,
        "max_error_estimate_m": float(np.max(sig["err_m"])),
        "integration": f"classical RK4, {c['substeps']} substeps per tick, inputs held over "
                       "the tick; error estimate |x_h - x_2h| / 15 of the plane "
                       "displacements (local, per tick; a running maximum)",
        "certificate_covers": f"the linearized loop before the faults ("
                              f"{str(c.get('model', 'nl_rotor')).split(' ')[0]} about the "
                              "centred rotor at bias; no contact, saturation or power loss)",
        "spin_hz": {"first": float(sig["spin_hz"][0]), "last": float(sig["spin_hz"][-1])},
        "whirl_window_s": WINDOW_S,
    }


def drop_jobs(results) -> list:
    """Figure jobs (:func:`amblab.plots.figure_jobs`) of a contact run."""
    c = results.meta.get("contact")
    if c is None or "contact_force" not in results.signals:
        return []
    sig = drop_signals(results)
    t = min(_trip_s(results), float(sig["t_s"][-1]))
    cb, gap = c["backup_bearing"]["clearance_m"], c["actuator"]["gap_m"]

    def whirl(fig):
        tracks = {p: r["whirl"] for p, r in _tracks(results, sig, c).items()}
        whirl_figure(sig, tracks, t, fig=fig)

    return [("drop_orbit.png", SIZES["drop_orbit.png"],
             lambda fig: orbit_figure(sig, cb, gap, t, fig=fig)),
            ("drop_contact.png", SIZES["drop_contact.png"],
             lambda fig: contact_figure(sig, t, fig=fig)),
            ("drop_whirl.png", SIZES["drop_whirl.png"], whirl)]


def format_drop(table: dict) -> str:
    """The drop report as text (printed by ``amblab run``)."""
    if "planes" not in table:
        return ""
    rows = [("plane", "peak force [N]", "peak pen. [um]", "in contact", "backward whirl",
             "race end [Hz]", "dissipated [J]")]
    for name, p in table["planes"].items():
        bw = p["backward_whirl"]
        whirl = (f"from {bw['starts_s']:.3g} s, up to {bw['max_hz']:.4g} Hz" if bw["occurs"]
                 else "none")
        rows.append((name, f"{p['peak_contact_force_n']:.4g}",
                     f"{1e6 * p['peak_penetration_m']:.4g}",
                     f"{100 * p['contact_fraction']:.0f} %", whirl,
                     f"{p['race_speed_hz']['final']:.4g}", f"{p['dissipated_j']:.4g}"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["drop onto the backup bearings (after the first fault at "
             f"{table.get('t_first_fault_s')} s; largest RK4 error estimate "
             f"{table['max_error_estimate_m']:.2g} m)"]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
              for r in rows]
    if any(p["beyond_magnetic_gap"] for p in table["planes"].values()):
        lines.append("note: an orbit reached the magnetic gap: the model's rigid stator is "
                     "left there (read the force as running away, not as a prediction)")
    return "\n".join(lines)


TABLES["drop"] = drop_table
TABLE_FIGURES["drop"] = drop_jobs
TABLE_TEXT["drop"] = format_drop
