"""Session 35 probe: a run's fixed selection trials, trial by trial (target speeds, load, seconds up
and fitness of each direction), for the genomes given.

    python results/probes/select_by_trial.py results/gpu_run/g13 results/gpu_run/g13/champion.npz \
        results/champion.npz | grep -v warp > results/probes/g13_select_by_trial.txt  # ~1 min, CPU
"""

import sys

import jax.numpy as jnp
import numpy as np
from _run import selection_walks

from tangojax import fitness, genome, trials

RUN, NAMES = sys.argv[1], sys.argv[2:]
genes = jnp.stack([jnp.asarray(genome.load(n)[0], jnp.float32) for n in NAMES])
cfg, key, score, res, _ = selection_walks(RUN, genes)
sc = trials.scenarios(key, genes, cfg)
shape = (len(NAMES), cfg.trials, 2)
v = np.asarray(sc.target_velocity_m_s).reshape(shape)
load = np.asarray(sc.load_kg).reshape(shape)
per_dir = np.asarray(
    fitness.fitness_from_result(res, cfg.fitness_units, cfg.torque_measure, cfg.pitch_reference)
)
t = np.asarray(res.seconds_walked)
scored = cfg.heavy_direction_score or cfg.direction_score
print(f"{RUN}: {cfg.trials} selection trials, {cfg.standing_trials} unpushed, "
      f"{cfg.heavy_trials} heavy (scored {scored}); each column forward/backward")  # fmt: skip
for i, n in enumerate(NAMES):
    print(n, "score", float(score[i]))
    for j in range(cfg.trials):
        print(f"  trial {j:2d} v {v[i, j, 0]:+.3f}/{v[i, j, 1]:+.3f} load {load[i, j, 0]:6.1f} kg"
              f"  t {t[i, j, 0]:5.2f}/{t[i, j, 1]:5.2f}"
              f"  fit {per_dir[i, j, 0]:.3f}/{per_dir[i, j, 1]:.3f}")  # fmt: skip
