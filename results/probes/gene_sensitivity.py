"""Session 21 probe: which genes move the 200 % walk's torque, and which the unloaded walk's
(why the GA lowers Fig. 6's ratio by the unloaded torque, results/EVOLUTION.md session 21).

    python results/probes/gene_sensitivity.py results/champion.npz --delta 0.03 --seconds 60

Walks the genome and, for every gene, the genome with that gene moved by ±--delta (its [0, 1]
encoding, clipped), pushed to 0.25 m/s for --seconds unloaded and with --load % of its own body
mass on the torso, one key (split(--seed)[0], load.py's seed 0 left unseen) for all, in one
batched call. Prints the genes whose step changes the torque per metre the most, with the
change at each load and in the ratio, for the moves that stay up at both loads; --out writes
them all as JSON.
"""

import argparse
import json
import sys
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _run import course, walks  # noqa: E402

from tangojax import genome, sim  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("genome")
p.add_argument("--delta", type=float, default=0.03)
p.add_argument("--seconds", type=float, default=60.0)
p.add_argument("--load", type=float, default=200.0)
p.add_argument("--seed", type=int, default=9)
p.add_argument("--top", type=int, default=12)
p.add_argument("--out", default=None)
a = p.parse_args()

g, meta = genome.load(a.genome)
names = genome.gene_names()
n = g.size
moves = [g[None]]
for sign in (1.0, -1.0):
    step = np.eye(n, dtype=np.float32) * sign * a.delta
    moves.append(np.clip(g[None] + step, 0.0, 1.0))
genes = np.concatenate(moves).astype(np.float32)  # (1 + 2n, genes): the genome, then +, then -
body_kg = np.asarray(jax.vmap(sim.body_mass_kg)(genes))  # its own mass, kg
loads = np.stack([np.zeros_like(body_kg), a.load / 100.0 * body_kg], 1).reshape(-1)
key = jax.random.split(jax.random.PRNGKey(a.seed), 1)[0]
res, wall = walks(a.seconds, meta, np.repeat(genes, 2, axis=0), key, 0.25, loads)
up = ~np.asarray(res.fell).reshape(-1, 2)
_, per_m, _ = course(res, (-1, 2), 0.25 * a.seconds)  # torque per metre; NaN under 0.5 m walked
ratio = per_m[:, 1] / per_m[:, 0]
print(f"{2 * len(genes)} walks × {a.seconds:g} s in {wall:.0f} s (key seed {a.seed})")
print(f"the genome: up {up[0].tolist()}, torque/m {per_m[0, 0]:.1f} → {per_m[0, 1]:.1f}, "
      f"ratio {ratio[0]:.3f}")  # fmt: skip
rows = []
for i in range(1, len(genes)):
    j, sign = (i - 1) % n, (1 if i <= n else -1)
    rows.append(dict(gene=names[j], index=j, sign=sign, up_0=bool(up[i, 0]), up_load=bool(up[i, 1]),
                     d_torque_per_m_0=float(per_m[i, 0] - per_m[0, 0]),
                     d_torque_per_m_load=float(per_m[i, 1] - per_m[0, 1]),
                     d_ratio=float(ratio[i] - ratio[0])))  # fmt: skip
ok = [r for r in rows if r["up_0"] and r["up_load"]]
fell = [
    f"{r['gene']}{'+' if r['sign'] > 0 else '-'}" for r in rows if not (r["up_0"] and r["up_load"])
]
print(f"{len(ok)} of {len(rows)} moves up at both loads; fell: {', '.join(fell) or 'none'}")


def show(title, order):
    print(title)
    for r in sorted(ok, key=order)[: a.top]:
        print(f"  {r['gene']:>24s} {'+' if r['sign'] > 0 else '-'}: 0 % "
              f"{r['d_torque_per_m_0']:+7.1f}, {a.load:g} % {r['d_torque_per_m_load']:+7.1f}, "
              f"ratio {r['d_ratio']:+.4f}")  # fmt: skip


show(f"largest |change| of the {a.load:g} % torque per metre (N·m·s/m), ±{a.delta:g} per gene:",
     lambda r: -abs(r["d_torque_per_m_load"]))  # fmt: skip
show("lowest ratio:", lambda r: r["d_ratio"])
if a.out:
    base = dict(up=up[0].tolist(), torque_per_m=per_m[0].tolist(), ratio=float(ratio[0]))
    with open(a.out, "w") as f:
        json.dump(dict(command="python " + " ".join(sys.argv), genome=a.genome,
                       delta=a.delta, seconds=a.seconds, load_pct=a.load, seed=a.seed,
                       base=base, moves=rows), f, indent=1)  # fmt: skip
    print(f"wrote {a.out}")
