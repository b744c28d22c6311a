"""Session 36 probe: a run's selection score on its own fixed key against the same trial layout
drawn with keys the run never saw, for the genomes given.

    python results/probes/heldout_select.py results/gpu_run/g16 results/gpu_run/g16/champion.npz \
        results/probes/g13_gen154.npz results/champion.npz --keys 6 --out F.json  # ~4 min, CPU

The champion is the best of every generation's top few on ONE fixed draw of the trials
(`fitness.select_key`), so over hundreds of generations it can be chosen for that draw's noise
and starting states. If its score on new draws falls well below its score on the fixed one,
and below genomes that were not chosen on that draw, the choice overfits the draw.
"""

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from _run import selection_setup

from tangojax import fitness, genome

p = argparse.ArgumentParser()
p.add_argument("run", help="a run folder with config.json (its evaluation and --select-trials)")
p.add_argument("genomes", nargs="+")
p.add_argument("--keys", type=int, default=6, help="new draws of the trial layout")
p.add_argument("--out", required=True)
a = p.parse_args()
cfg, fixed = selection_setup(a.run)  # the run's selection trials and its one key
genes = jnp.stack([jnp.asarray(genome.load(n)[0], jnp.float32) for n in a.genomes])
# one compile, one call per draw: jax.vmap of it over the keys would walk them all in one vmapped
# batch outside sim.map_walks's CPU sub-batches, and on the 2-core CPU that hung (session 36, as
# in EVOLUTION.md's "CPU hang at 2000 walks")
evaluate = fitness.make_evaluate(cfg)


def walk(key):
    score, res = jax.device_get(evaluate(key, genes))
    fell = np.asarray(res.fell).reshape(len(a.genomes), -1).mean(1)  # of the trials' walks
    return np.asarray(score), fell


t0 = time.time()
fixed_score, fixed_fell = walk(fixed)
new = [walk(jax.random.fold_in(fixed, 1 + k)) for k in range(a.keys)]  # never the run's key
scores = np.stack([s for s, _ in new])  # (keys, genomes)
falls = np.stack([f for _, f in new])
out = {"run": a.run, "trials": cfg.trials, "keys": a.keys, "wall_s": time.time() - t0, "rows": []}
for i, n in enumerate(a.genomes):
    row = {
        "genome": n,
        "fixed_key_score": float(fixed_score[i]),
        "fixed_key_fell_fraction": float(fixed_fell[i]),
        "new_key_scores": scores[:, i].tolist(),
        "new_key_mean": float(scores[:, i].mean()),
        "new_key_std": float(scores[:, i].std(ddof=1)) if a.keys > 1 else 0.0,
        "new_key_fell_fraction": float(falls[:, i].mean()),
    }
    out["rows"].append(row)
    print(f"{n}: fixed key {row['fixed_key_score']:.3f} (fell {row['fixed_key_fell_fraction']:.0%})"
          f", {a.keys} new keys {row['new_key_mean']:.3f} ± {row['new_key_std']:.3f}"
          f" (fell {row['new_key_fell_fraction']:.0%})", flush=True)  # fmt: skip
Path(a.out).write_text(json.dumps(out, indent=1))
print(f"wrote {a.out} ({out['wall_s']:.0f} s)")
