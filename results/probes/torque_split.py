"""Session 14 probe: where the torque goes, per joint, in 40 s walks at 0.25 m/s with 0, 100
and 200 % load (two keys each), plus the stance knee's mean angle and the mean push force.

    python results/probes/torque_split.py results/champion.npz

load.py now records the same per-joint split over 60 m (`torque_by_joint_over_distance_nms`).
"""

import sys

import jax
import numpy as np

from tangojax import body, genome, sim

g, meta = genome.load(sys.argv[1])
cfg = sim.SimConfig(seconds=40.0, record_every=1, **genome.walk_settings(meta))
walk = jax.jit(lambda s: sim.rollout(body.base_model(), s, cfg))
for pct in (0, 100, 200):
    for seed in (0, 1):
        sc = sim.scenario(g, jax.random.PRNGKey(seed), 0.25, load_kg=float(sim.load_kg(g, pct)))
        res, tr = jax.device_get(walk(sc))
        d = float(res.distance_m)
        per_m = (np.abs(tr.torque_nm) * body.TIMESTEP_S).sum(0) / d  # N·m·s per m, 6 joints
        knee = np.where(tr.foot_force_n[:, 0] > 1, tr.qpos[:, 4], np.nan)  # left, in stance
        print(
            f"{pct:3d} % key {seed}: up {float(res.seconds_walked):.1f} s, {d:.2f} m; N·m·s/m "
            f"hip L/R {per_m[0]:.0f} {per_m[3]:.0f}, knee {per_m[1]:.0f} {per_m[4]:.0f}, "
            f"ankle {per_m[2]:.0f} {per_m[5]:.0f}, total {per_m.sum():.0f}; stance knee "
            f"{np.nanmean(knee):.3f} rad; push {np.mean(tr.push_force_n):.1f} N"
        )
