# %% [markdown]
# # rotor-drop: the rotor falls onto its backup bearings
#
# The Xu, Chen & Liu (2017) rotor (57 kg, Table 1 mass properties and k_i, k_x) on two
# nonlinear AMB pairs at 100 Hz (6000 rpm), levitated by a decentralized PID, the
# amplifiers' power lost at 0.1 s: the coil currents decay through L/R, the rotor drops onto
# its backup bearings (clearance 0.2 mm, half the magnetic gap) and spins down in contact for
# 3 s. Then a friction sweep: the friction coefficient at which backward whirl sets in (the
# same question for the scenario file's loop: `amblab sweep --example rotor-drop-friction`).
#
# Run it as a script (`python examples/rotor_drop.py [OUTDIR]`) or cell by cell. The gap,
# coil, amplifier and backup bearing are assumptions (Table 1 gives none; see
# `amblab.plants.drop.xu2017_drop_rotor`).

# %%
import json
import sys
from pathlib import Path

from amblab.studies.drop import friction_sweep, rotor_drop

OUT = Path(sys.argv[1] if len(sys.argv) > 1 else "out/rotor_drop")
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The drop: levitated, power lost at 0.1 s, 3 s in contact
# The loop is certified on its linearization first (the certificate says it covers the
# linearized loop only); the nonlinear block is integrated by RK4, 10 substeps per 0.1 ms tick.

# %%
study = rotor_drop(duration_s=3.0)
rep = study.summary()
for plane, r in rep["planes"].items():
    bw = r["backward_whirl"]
    whirl = (f"from {bw['starts_s']:.3g} s up to {bw['max_hz']:.4g} Hz" if bw["occurs"]
             else "none")
    print(f"plane {plane}: peak contact force {r['peak_contact_force_n']:.4g} N, peak "
          f"penetration {r['peak_penetration_m'] * 1e6:.3g} um, in contact "
          f"{100 * r['contact_fraction']:.1f} % of the time, backward whirl {whirl}, race "
          f"{r['race_speed_hz']['final']:.4g} Hz at the end, dissipated "
          f"{r['dissipated_j']:.4g} J" + (", ORBIT BEYOND THE MAGNETIC GAP"
                                          if r["beyond_magnetic_gap"] else ""))
print(f"spin {rep['spin_hz']['first']:.4g} -> {rep['spin_hz']['last']:.4g} Hz; largest RK4 "
      f"error estimate {rep['max_error_estimate_m']:.3g} m; {rep['us_per_tick']:.3g} us per tick")
print(f"certificate: spectral radius {rep['certificate']['spectral_radius']:.6f} "
      f"({rep['certificate']['covers']})")
study.plot(OUT)
(OUT / "drop_summary.json").write_text(json.dumps(rep, indent=1, default=str))

# %% [markdown]
# ## Friction sweep: where does backward whirl set in?
# "Sets in" in a run: at least 20 % of the 20 ms whirl windows after the trip backward; each
# friction coefficient is dropped three times (plane B's unbalance at 0, 60, 120 degrees:
# whether a drop whirls is sensitive to the bounces before), the onset is the smallest mu at
# which at least half of the runs whirl.

# %%
sweep = friction_sweep([0.02, 0.05, 0.1, 0.2, 0.3], duration_s=2.0)
for row in sweep["rows"]:
    print(f"mu = {row['mu']:.3g}: backward whirl in {100 * row['whirl_runs']:.0f} % of the "
          f"runs, up to {max(r['max_backward_hz'] for r in row['runs']):.4g} Hz")
print(f"backward whirl sets in at mu = {sweep['onset_mu']}")
(OUT / "friction_sweep.json").write_text(json.dumps(sweep, indent=1))
