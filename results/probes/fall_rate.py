"""Session 36 probe: how often genomes fall, unloaded, at given push targets over many keys.

    python results/probes/fall_rate.py results/gpu_run/g16/champion.npz results/champion.npz \
        --speeds 0.25,0.3,-0.25 --keys 40 --seconds 10  # ~1 min, CPU

Per genome, every speed × key walks in ONE batched call (`_run.walks`), keys
`split(PRNGKey(--seed), --keys)`, the same keys at every speed. Prints the share that fell and
the median time of the falls.
"""

import argparse

import _run
import jax
import numpy as np

from tangojax import genome

p = argparse.ArgumentParser()
p.add_argument("genomes", nargs="+")
p.add_argument("--speeds", default="0.25,0.3,-0.25", help="push targets, m/s (comma-separated)")
p.add_argument("--keys", type=int, default=40)
p.add_argument("--seconds", type=float, default=10.0)
p.add_argument("--seed", type=int, default=7)
a = p.parse_args()
speeds = np.float32([float(s) for s in a.speeds.split(",")])
keys = jax.random.split(jax.random.PRNGKey(a.seed), a.keys)
for name in a.genomes:
    g, meta = genome.load(name)
    n = len(speeds) * a.keys
    genes, all_keys = np.repeat(g[None], n, 0), np.tile(keys, (len(speeds), 1))
    res, wall = _run.walks(a.seconds, meta, genes, all_keys, np.repeat(speeds, a.keys), np.zeros(n))
    fell = np.asarray(res.fell).reshape(len(speeds), a.keys)
    t = np.asarray(res.seconds_walked).reshape(len(speeds), a.keys)
    for i, v in enumerate(speeds):
        falls = t[i][fell[i]]
        when = f", median fall at {np.median(falls):.2f} s" if falls.size else ""
        print(f"{name} {v:+.2f} m/s: fell {fell[i].mean():.0%} of {a.keys}{when}")
    print(f"  ({n} walks × {a.seconds:g} s in {wall:.0f} s)", flush=True)
