"""Session 34 probe: why the push's moment about the hips does not add to the hips' torque.

    python results/probes/torso_lean.py results/champion.npz runs/cpu57/champion.npz \
        --out results/probes/torso_lean.json

Each genome walks 40 s at 0.25 m/s (key 0) with 0, 100 and 200 % load, pushed at the torso's COM
and at the hip. Static balance of the torso body about the hip (pitch θ positive forward, z_c its
COM above the hip, m its mass with the load, F the push): gravity pitches it forward by
m g z_c sin θ, a push at the COM by F z_c cos θ, and the hips hold the rest. Leaning back to
tan θ = −F / (m g) cancels the push's moment with gravity's, so the hips need not pay it. The
probe sets the mean lean beside that angle, and the mean signed moment the torso gets from both
hips (Σ τ_hip, N·m, positive pitching it forward) beside the mean static moment
m g z_c sin θ + F z_c cos θ (COM push only), which they would hold if the torso stood still.
"""

import argparse
import json

import numpy as np
from _run import traced_walk

from tangojax import genome, sim

G_M_S2 = 9.81
p = argparse.ArgumentParser()
p.add_argument("genomes", nargs="+")
p.add_argument("--out", required=True)
a = p.parse_args()
out = {"velocity_m_s": 0.25, "seconds": 40.0, "rows": []}
for path in a.genomes:
    g, meta = genome.load(path)
    for point in sim.PUSH_POINTS:
        for pct in (0, 100, 200):
            res, tr, m, zc = traced_walk(meta, g, pct, 0, 40.0, push_point=point)
            up = np.asarray(tr.alive)
            f, th = np.asarray(tr.push_force_n)[up], np.asarray(tr.qpos)[up, 2]
            tau = np.asarray(tr.torque_nm)[up]
            # the hips' axis is −y: their torque τ on the thigh is +τ about +y on the torso
            hips = tau[:, 0] + tau[:, 3]
            static = m * G_M_S2 * zc * np.sin(th) + (f * zc * np.cos(th) if point == "com" else 0)
            row = {
                "genome": path,
                "push_point": point,
                "load_pct": pct,
                "seconds_up": float(res.seconds_walked),
                "fell": bool(res.fell),
                "torso_kg": m,
                "zc_m": zc,
                "push_n": float(f.mean()),
                "lean_deg": float(np.degrees(th.mean())),
                "lean_cancelling_push_deg": float(np.degrees(np.arctan(-f.mean() / (m * G_M_S2)))),
                "hips_signed_nm": float(hips.mean()),
                "static_moment_nm": float(static.mean()),
                "hips_abs_nm": float(np.abs(tau[:, [0, 3]]).sum(1).mean()),
            }
            out["rows"].append(row)
            print(f"{path} {point} {pct:3d} %: up {row['seconds_up']:.1f} s, push "
                  f"{row['push_n']:.1f} N, lean {row['lean_deg']:+.2f}° (cancelling "
                  f"{row['lean_cancelling_push_deg']:+.2f}°), hips Στ {row['hips_signed_nm']:+.2f}"
                  f" N·m (static {row['static_moment_nm']:+.2f}), Σ|τ| "
                  f"{row['hips_abs_nm']:.1f}")  # fmt: skip
with open(a.out, "w") as fh:
    json.dump(out, fh, indent=1)
print("wrote", a.out)
