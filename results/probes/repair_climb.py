"""Session 26 probe: a (1 + λ) hill climb that repairs a cheap 200 % carrier's fast walks.

Blends of the champion and A52's cheapest carrier (`blend_screen.py`) carry 200 % at a ratio
near 1.68–1.70 on the screen course but fall now and then at −0.25 or −0.3 m/s. Each iteration
walks the parent and --mutants mutants (operators.mutate of width --mutation on each gene with
probability --mutation-prob) at --speeds, --trials keys each (new keys every iteration, from
fold_in(PRNGKey(--seed), iteration): apart from velocity.py's seed 0, pareto_screen's 9 and
blend_screen's 5), for --seconds, and over Fig. 6's course at 0 and 200 % (pop_load_screen's
course: key split(PRNGKey(9))[0], 0.25 m/s, 240 s). A mutant replaces the parent if it covers
60 m at both loads with a ratio ≤ --max-ratio and fell less on the same keys, or as little and
at a lower ratio. Lower falls first, then lower ratio: the falls are the defect being mended.

    python results/probes/repair_climb.py --start results/probes/a52_screen39_blend0.74.npz

Writes the trace as JSON (--out) and the last parent as --save (a genome file for
velocity.py, noise.py and load.py, which test it on keys the climb never walked).
"""

import argparse
import json
import sys
import time
from pathlib import Path

import jax
import numpy as np
from _run import load_course, save_genome, screen_key, speed_grid

from tangojax import genome, operators

p = argparse.ArgumentParser()
p.add_argument("--start", required=True, help="genome file the climb starts from")
p.add_argument("--iterations", type=int, default=8)
p.add_argument("--mutants", type=int, default=15)
p.add_argument("--mutation", type=float, default=0.04)
p.add_argument("--mutation-prob", type=float, default=0.1)
p.add_argument("--speeds", type=float, nargs="+", default=[-0.3, -0.25, 0.3])
p.add_argument("--trials", type=int, default=8)
p.add_argument("--seconds", type=float, default=20.0)
p.add_argument("--seed", type=int, default=11)
p.add_argument("--max-ratio", type=float, default=1.71)
p.add_argument("--out", default=str(Path(__file__).with_name("repair_climb.json")))
p.add_argument("--save", default=None, help="genome file for the last parent (default: none)")
a = p.parse_args()
for name, ok in (("iterations", a.iterations >= 1), ("mutants", a.mutants >= 1),
                 ("trials", a.trials >= 1), ("seconds", a.seconds > 0),
                 ("mutation", 0 < a.mutation <= 1), ("mutation-prob", 0 < a.mutation_prob <= 1),
                 ("max-ratio", a.max_ratio > 0)):  # fmt: skip
    if not ok:
        sys.exit(f"repair_climb.py: error: --{name} is out of range")

parent, meta = genome.load(a.start)
parent = np.asarray(parent, np.float32)
speeds = np.asarray(a.speeds, np.float32)
loads_pct = np.float32([0.0, 200.0])
course_m, course_v = 60.0, 0.25
n, s, t = a.mutants + 1, len(speeds), a.trials


def score(cands, it):
    """(falls (n,), ratio (n,), covered (n,)) of candidates (n, genes) in iteration `it`."""
    keys = jax.random.split(jax.random.fold_in(jax.random.PRNGKey(a.seed), it), t)
    fell, _, wv = speed_grid(a.seconds, meta, cands, speeds, keys)
    _, per_m, covered, _, wl = load_course(meta, cands, loads_pct, screen_key(), course_m, course_v)
    return fell, per_m[:, 1] / per_m[:, 0], covered.all(axis=1), wv + wl


rng = jax.random.PRNGKey(a.seed + 1)
trace, t0 = [], time.time()
for it in range(a.iterations):
    rng, k_mut, k_pick = jax.random.split(rng, 3)
    grown = np.asarray(operators.mutate(k_mut, np.tile(parent, (a.mutants, 1)), a.mutation))
    pick = np.asarray(jax.random.uniform(k_pick, grown.shape)) < a.mutation_prob
    cands = np.concatenate([parent[None], np.where(pick, grown, parent)]).astype(np.float32)
    fell, ratio, covered, wall = score(cands, it)
    falls = fell.sum(axis=(1, 2))
    ok = covered & (ratio <= a.max_ratio)
    ok[0] = False  # the parent is the bar, not a candidate
    better = ok & ((falls < falls[0]) | ((falls == falls[0]) & (ratio < ratio[0])))
    rank = np.lexsort((ratio, falls))  # fewest falls, then cheapest
    best = next((int(i) for i in rank if better[i]), None)
    row = {"iteration": it, "parent_falls": int(falls[0]),
           "parent_falls_by_speed": fell[0].sum(axis=1).tolist(),
           "parent_ratio": float(ratio[0]), "parent_covered": bool(covered[0]),
           "accepted": best, "wall_s": wall,
           "candidates": [{"falls": int(f), "ratio": float(r) if np.isfinite(r) else None,
                           "covered": bool(c)}
                          for f, r, c in zip(falls, ratio, covered, strict=True)]}  # fmt: skip
    if best is not None:
        row |= {"new_falls": int(falls[best]), "new_ratio": float(ratio[best])}
        parent = cands[best]
    trace.append(row)
    print(f"iteration {it}: parent falls {int(falls[0])} {fell[0].sum(axis=1).tolist()} at "
          f"ratio {ratio[0]:.3f}; " + (f"took #{best}: falls {int(falls[best])}, ratio "
          f"{ratio[best]:.3f}" if best is not None else "kept it") + f" ({wall:.0f} s)",
          flush=True)  # fmt: skip

report = {"command": "python results/probes/repair_climb.py " + " ".join(sys.argv[1:]),
          "start": a.start, "seed": a.seed, "speeds_m_s": a.speeds, "trials": t,
          "seconds": a.seconds, "mutants": a.mutants, "mutation": a.mutation,
          "mutation_prob": a.mutation_prob, "max_ratio": a.max_ratio,
          "wall_s": time.time() - t0, "iterations": trace}  # fmt: skip
if a.save:
    save_genome(a.save, parent, meta, climbed_from=f"{a.start} ({a.iterations} iterations, "
                f"seed {a.seed})")  # fmt: skip
    report["saved"] = a.save
Path(a.out).write_text(json.dumps(report, indent=1))
print(f"wrote {a.out}" + (f" and {a.save}" if a.save else ""))
