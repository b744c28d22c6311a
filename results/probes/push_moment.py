"""Session 33 probe: how much of the loaded torque is the push's moment, and whether the champion
walks when the push acts at the hip instead of the torso's centre of mass.

    python results/probes/push_moment.py results/champion.npz --out results/probes/push_moment.json

Part 1 walks 40 s at 0.25 m/s with 0, 100 and 200 % load (keys 0 and 1) and sets beside the mean
|τ| of the hips and of the ankles (both legs, N·m) the mean moment of the push about the hip,
F · z_c · cos(pitch), and about the ankle, F · (standing hip height − ankle height + z_c), where
z_c is the torso body's COM above the hip (`_run.traced_walk`, load included). The ankle
figure is an estimate: it takes the stance leg as straight, as the champion's is (session 14).
Part 2 walks the same genome with `SimConfig.push_point="hip"`: the 60 m course at 0 and 200 %
and 20 s at ±0.1, ±0.2, ±0.3 m/s, 5 keys each.
"""

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np
from _run import speed_grid, traced_walk, walks

from tangojax import body, genome, sim

p = argparse.ArgumentParser()
p.add_argument("genome")
p.add_argument("--out", required=True)
a = p.parse_args()
g, meta = genome.load(a.genome)
params = body.from_genes(jnp.asarray(g[: body.NUM_GENES]))
hip_h = float(params.standing_hip_height_m()) - body.ANKLE_HEIGHT_M  # hip above the ankle, m
out = {"genome": a.genome, "velocity_m_s": 0.25, "moment": [], "hip_push": {}}

t0 = time.time()
for pct in (0, 100, 200):
    for seed in (0, 1):
        res, tr, _, zc = traced_walk(meta, g, pct, seed, 40.0, push_point="com")
        up = np.asarray(tr.alive)
        f, pitch = np.asarray(tr.push_force_n)[up], np.asarray(tr.qpos)[up, 2]
        tau = np.abs(np.asarray(tr.torque_nm)[up])
        row = {
            "load_pct": pct,
            "key": seed,
            "seconds_up": float(res.seconds_walked),
            "push_n": float(f.mean()),
            "zc_m": zc,
            "hips_nm": float(tau[:, [0, 3]].sum(1).mean()),
            "ankles_nm": float(tau[:, [2, 5]].sum(1).mean()),
            "knees_nm": float(tau[:, [1, 4]].sum(1).mean()),
            "push_moment_hip_nm": float(np.mean(f * zc * np.cos(pitch))),
            "push_moment_ankle_nm": float(np.mean(f * (hip_h + zc * np.cos(pitch)))),
        }
        out["moment"].append(row)
        print(f"{pct:3d} % key {seed}: up {row['seconds_up']:.1f} s, push {row['push_n']:.1f} N, "
              f"z_c {zc:.3f} m; hips {row['hips_nm']:.1f} N·m (push moment "
              f"{row['push_moment_hip_nm']:.1f}), ankles {row['ankles_nm']:.1f} (push moment "
              f"{row['push_moment_ankle_nm']:.1f}), knees {row['knees_nm']:.1f}")  # fmt: skip
out["moment_wall_s"] = time.time() - t0

t0 = time.time()
speeds = (-0.3, -0.2, -0.1, 0.1, 0.2, 0.3)
fell, _, _ = speed_grid(20.0, meta, g[None], speeds, jax.random.split(jax.random.PRNGKey(0), 5),
                        push_point="hip")  # fmt: skip
out["hip_push"]["velocity_20s"] = {f"{v:+.1f}": int(fell[0, i].sum()) for i, v in enumerate(speeds)}
r, _ = walks(240.0, meta, np.stack([g, g]), jax.random.split(jax.random.PRNGKey(0), 2), 0.25,
             [0.0, float(sim.load_kg(g, 200))], push_point="hip")  # fmt: skip
course = {}
for i, pct in enumerate(("0", "200")):
    course[pct] = {"distance_m": float(r.distance_m[i]), "fell": bool(r.fell[i]),
                   "seconds_up": float(r.seconds_walked[i])}  # fmt: skip
out["hip_push"]["course_60m"] = course
out["hip_push_wall_s"] = time.time() - t0
print(
    "push at the hip: falls of 5 per speed",
    out["hip_push"]["velocity_20s"],
    "; 60 m course",
    out["hip_push"]["course_60m"],
)
with open(a.out, "w") as fh:
    json.dump(out, fh, indent=1)
print("wrote", a.out)
