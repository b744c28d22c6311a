"""G5's selection trials, trial by trial, for three genomes (results/EVOLUTION.md, session 11).

    python results/probes/select_scores.py > results/probes/select_scores.txt   # ~2 min on CPU

The 20 fixed trials of `--select-trials 20 --select-seed 0` under G5's evaluation
(results/gpu_run/g5/config.json: loads U[0, 200 %], speeds U[0.1, 0.35] m/s, 3 unpushed):
each genome's score, and per trial (sorted by load) the seconds walked forward and backward
and the trial's fitness (the worse direction). Another run's selection trials (session 17):

    python results/probes/select_scores.py runs/cpu37 results/champion.npz runs/cpu37/champion.npz
"""

import sys

import jax
import jax.numpy as jnp
import numpy as np
from _run import selection_walks

from tangojax import fitness, genome, sim

NAMES = ["results/probes/g4_gen417.npz", "results/probes/g5_gen45.npz", "results/champion.npz"]
RUN = "results/gpu_run/g5"
if len(sys.argv) > 2:
    RUN, NAMES = sys.argv[1], sys.argv[2:]

genes = jnp.stack([jnp.asarray(genome.load(n)[0], jnp.float32) for n in NAMES])
cfg, key, score, res, _ = selection_walks(RUN, genes)  # make_select_fn's trials and key
shape = (len(NAMES), cfg.trials, 2)
load_kg = np.asarray(fitness.trial_scenarios(key, genes, cfg).load_kg).reshape(shape)
per_trial = np.asarray(fitness.trial_scores(res, cfg))  # as the evaluation scores them
walked_s = np.asarray(res.seconds_walked)
mass_kg = np.asarray(jax.vmap(sim.body_mass_kg)(genes))
for i, name in enumerate(NAMES):
    pct = 100 * load_kg[i, :, 0] / mass_kg[i]
    order = np.argsort(pct)
    print(
        f"{name}: score {float(score[i]):.3f} over {cfg.trials} trials (body {mass_kg[i]:.1f} kg)"
    )
    print("  load %  ", " ".join(f"{v:5.0f}" for v in pct[order]))
    print("  t fwd s ", " ".join(f"{v:5.1f}" for v in walked_s[i, order, 0]))
    print("  t bwd s ", " ".join(f"{v:5.1f}" for v in walked_s[i, order, 1]))
    print("  fitness ", " ".join(f"{v:5.2f}" for v in per_trial[i, order]))
