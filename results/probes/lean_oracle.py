"""Session 36 probe: how much of the loaded torque a torso leaning into the push would save.

    python results/probes/lean_oracle.py results/champion.npz --out results/probes/lean_oracle.json

Our stance hip (Fig. 2 (a)) reads pitch and pitch rate only, so no gene sets the lean it holds
(session 35). Here the stance hip's pitch input is read as pitch − θ_off, a fixed offset the probe
hands it (an oracle: no sensor of ours gives it), so the stance hip holds the torso about θ_off
instead of upright; θ_off < 0 leans back, into a forward push. Each offset walks load.py's 60 m
course (0.25 m/s, key seed 0, as load.py) at 0, 100 and 200 % load in one batched call (one
compile per offset). If no offset lowers the 200 % torque more than the unloaded one, the lean is
not the lever for Fig. 6's ratio. --also-com offsets the COM neuron's pitch input by θ_off too,
so the stepping reflex reads the held lean as upright.
"""

import argparse
import json

import _run
import jax
import numpy as np

from tangojax import controller, genome

p = argparse.ArgumentParser()
p.add_argument("genome")
p.add_argument("--offsets-deg", default="0,-1,-2,-3,-4,-6,2")
p.add_argument("--loads-pct", default="0,100,200")
p.add_argument("--also-com", action="store_true", help="offset the COM neuron's pitch input too")
p.add_argument("--out", required=True)
a = p.parse_args()
offsets = [float(s) for s in a.offsets_deg.split(",")]
loads = [float(s) for s in a.loads_pct.split(",")]
g, meta = genome.load(a.genome)
key = jax.random.split(jax.random.PRNGKey(0), 1)[0]  # load.py's course key
drive = controller._drive
out = {
    "genome": a.genome,
    "also_com": a.also_com,
    "speed_m_s": 0.25,
    "distance_m": 60.0,
    "loads_pct": loads,
    "rows": [],
}
for off in offsets:
    th = float(np.radians(off))

    def shifted(p, state, act, s, wiring=controller.PAPER, th=th):
        rows = drive(p, state, act, s, wiring)
        rows = rows.at[:, controller.SH].add(-p.w_stance_hip[0] * th)  # w·(pitch − θ_off)
        if a.also_com:  # stepping then reads the held lean as upright too
            rows = rows.at[:, controller.COM].add(-p.w_com[0] * th)
        return rows

    controller._drive = shifted
    _run._rollout.cache_clear()  # retrace with this offset
    dist, per_m, covered, res, wall = _run.load_course(meta, g[None], loads, key)
    # (loads, joint) summed over both legs: hip, knee, ankle
    joints = np.asarray(res.torque_by_joint_nms).reshape(len(loads), 2, 3).sum(1)
    d = np.abs(dist[0])
    row = {
        "offset_deg": off,
        "covered": covered[0].tolist(),
        "distance_m": dist[0].tolist(),
        "torque_per_m": per_m[0].tolist(),
        "hip_knee_ankle_per_m": (joints / np.maximum(d, 1e-9)[:, None]).tolist(),
        "mean_abs_pitch_deg": np.degrees(np.asarray(res.mean_abs_pitch_rad)).tolist(),
        "mean_push_n": np.asarray(res.mean_push_force_n).tolist(),
        "ratio_200": float(per_m[0][-1] / per_m[0][0]),
        "wall_s": wall,
    }
    out["rows"].append(row)
    print(f"θ_off {off:+.0f}°: covered {row['covered']}, torque/m "
          + " ".join(f"{v:.0f}" for v in row["torque_per_m"])
          + f", ratio {row['ratio_200']:.3f}, |pitch| "
          + " ".join(f"{v:.2f}" for v in row["mean_abs_pitch_deg"])
          + "°, push " + " ".join(f"{v:.0f}" for v in row["mean_push_n"])
          + " N, hips/m " + " ".join(f"{r[0]:.0f}" for r in row["hip_knee_ankle_per_m"])
          + f" ({wall:.0f} s)", flush=True)  # fmt: skip
with open(a.out, "w") as fh:
    json.dump(out, fh, indent=1)
print("wrote", a.out)
