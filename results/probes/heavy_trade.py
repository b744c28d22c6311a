"""Session 17 probe: what a heavy-load run's population gained and lost on the run's fixed
selection trials, the heaviest ones apart from the rest (does the GA trade the 200 % trials?).

    python results/probes/heavy_trade.py runs/cpu37 [--out results/probes/heavy_trade_a37.json]

Walks the run's start genome (config.json's --init), its champion.npz and every genome of its
latest population on `fitness.select_config` of the run's evaluation (the trials of
`--select-trials`, one fixed key as `fitness.make_select_fn` draws it), one batched call, and
prints per genome group: the score (equation (2), higher is better), the mean trial fitness
over the heaviest-load trials and over the others, and the seconds walked forward and backward
in the heaviest.
"""

import argparse
import json
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
from _run import selection_walks

from tangojax import checkpoint, evolve, fitness, ga, genome, sim

p = argparse.ArgumentParser()
p.add_argument("run")
p.add_argument("--out", default=None, help="JSON file to write (default: none)")
a = p.parse_args()
run = Path(a.run)
config = json.loads((run / "config.json").read_text())
state = checkpoint.restore_latest(run / evolve.CHECKPOINT_DIR, ga.GAConfig(**config["ga"]))
pop = np.asarray(state.genomes).reshape(-1, sim.NUM_GENES)
start = genome.load(config["run"]["init"])[0]
champ = genome.load(str(run / evolve.CHAMPION_FILE))[0]
genes = jnp.asarray(np.concatenate([start[None], champ[None], pop]), jnp.float32)
cfg, key, score, res, wall = selection_walks(run, genes)  # make_select_fn's trials and key
per_trial = np.asarray(fitness.trial_scores(res, cfg))  # as the evaluation scores them
if cfg.heavy_trials:
    heavy = np.asarray(fitness.heavy_trials_mask(cfg))
else:  # no fixed heaviest trials: the trials with the top quarter of the drawn loads
    load_kg = np.asarray(fitness.trial_scenarios(key, genes[:1], cfg).load_kg)[::2]  # (trials,)
    heavy = load_kg >= np.quantile(load_kg, 0.75)
walked = np.asarray(res.seconds_walked)  # (genome, trial, direction)


def row(i):
    return {"score": float(score[i]), "heavy_fitness": float(per_trial[i, heavy].mean()),
            "other_fitness": float(per_trial[i, ~heavy].mean()),
            "heavy_walked_fwd_s": float(walked[i, heavy, 0].mean()),
            "heavy_walked_bwd_s": float(walked[i, heavy, 1].mean())}  # fmt: skip


groups = {"start": row(0), "champion": row(1)}
pop_rows = [row(i) for i in range(2, len(genes))]
for k in pop_rows[0]:
    groups.setdefault("population median", {})[k] = float(np.median([r[k] for r in pop_rows]))
groups["population best"] = max(pop_rows, key=lambda r: r["score"])
print(f"{run} generation {int(state.generation)}: {len(genes)} genomes on {cfg.trials} fixed "
      f"trials ({int(heavy.sum())} heaviest) in {wall:.0f} s")  # fmt: skip
print(f"{'':18} {'score':>7} {'heavy fit':>9} {'other fit':>9} {'heavy t fwd':>11} {'bwd s':>6}")
for name, r in groups.items():
    print(f"{name:18} {r['score']:7.3f} {r['heavy_fitness']:9.3f} {r['other_fitness']:9.3f} "
          f"{r['heavy_walked_fwd_s']:11.2f} {r['heavy_walked_bwd_s']:6.2f}")  # fmt: skip
if a.out:
    out = {"command": "python results/probes/heavy_trade.py " + " ".join(sys.argv[1:]),
           "generation": int(state.generation), "trials": cfg.trials,
           "heavy_trials": np.flatnonzero(heavy).tolist(), "groups": groups,
           "population": pop_rows}  # fmt: skip
    Path(a.out).write_text(json.dumps(out, indent=1))
    print(f"wrote {a.out}")
