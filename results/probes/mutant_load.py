"""Session 16 probe: how many of a genome's GA mutants still carry a heavy load (why G6/G7's
populations lost the champion's 200 %, results/EVOLUTION.md session 16).

    python results/probes/mutant_load.py results/champion.npz --mutants 128 --seconds 20

Draws --mutants children per mutation size m with `operators.mutate` as the GA applies it
(every gene with probability --gene-prob gets U[-m/2, m/2], clipped to [0, 1]), then walks the
genome and every child pushed to 0.25 m/s for --seconds unloaded and with --load % of its own
body mass on the torso, one key (split(--seed)[0]) for all, in one batched call. Prints, per m,
the fraction of children up the whole walk at each load and the torque-per-metre ratio (200 %
over 0 %) of those up at both; --save DIR also writes the --top children of lowest ratio as
DIR/mutant_<index>.npz.
"""

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

from tangojax import genome, operators, sim

p = argparse.ArgumentParser()
p.add_argument("genome")
p.add_argument("--sizes", type=float, nargs="+", default=[0.08, 0.04, 0.02])
p.add_argument("--gene-prob", type=float, default=0.1)
p.add_argument("--mutants", type=int, default=128)
p.add_argument("--seconds", type=float, default=20.0)
p.add_argument("--load", type=float, default=200.0)
p.add_argument("--seed", type=int, default=9)
p.add_argument("--save", default=None, help="folder for the --top children of lowest ratio")
p.add_argument("--top", type=int, default=4)
a = p.parse_args()

g, meta = genome.load(a.genome)
kmut, kwalk = jax.random.split(jax.random.PRNGKey(a.seed))
children = [g[None]]
for i, m in enumerate(a.sizes):
    km, kp = jax.random.split(jax.random.fold_in(kmut, i))
    base = jnp.broadcast_to(jnp.asarray(g), (a.mutants, g.size))
    mutated = operators.mutate(km, base, m)
    pick = jax.random.uniform(kp, base.shape) < a.gene_prob
    children.append(np.asarray(jnp.where(pick, mutated, base)))
genes = np.concatenate(children)  # (1 + sizes · mutants, genes): the genome first
body_kg = np.array([float(sim.load_kg(x, 100.0)) for x in genes])  # its own mass, kg
loads = np.stack([np.zeros_like(body_kg), a.load / 100.0 * body_kg], 1).reshape(-1)
cfg = sim.SimConfig(seconds=a.seconds, **genome.walk_settings(meta))
key = jax.random.split(kwalk, 1)[0]
sc = jax.vmap(sim.scenario, in_axes=(0, None, None, None, None, 0))(
    jnp.asarray(np.repeat(genes, 2, axis=0)), key, 0.25, 0.0, 0.0, jnp.asarray(loads, jnp.float32)
)
t0 = time.time()
res, _ = jax.device_get(jax.block_until_ready(sim.make_batched_rollout(cfg)(sc)))
up = ~np.asarray(res.fell).reshape(-1, 2)
per_m = np.asarray(res.torque_integral_nms).reshape(-1, 2) / np.maximum(
    np.abs(np.asarray(res.distance_m)).reshape(-1, 2), 1e-3
)
print(f"{len(sc.key)} walks × {a.seconds:g} s in {time.time() - t0:.0f} s (key seed {a.seed})")
print(f"the genome itself: up at 0 % {bool(up[0, 0])}, at {a.load:g} % {bool(up[0, 1])}; "
      f"torque/m {per_m[0, 0]:.1f} → {per_m[0, 1]:.1f}")  # fmt: skip
for i, m in enumerate(a.sizes):
    s = slice(1 + i * a.mutants, 1 + (i + 1) * a.mutants)
    u = up[s]
    both = u.all(1)
    ratio = per_m[s, 1] / per_m[s, 0]
    print(f"m = {m:g}, gene prob {a.gene_prob:g}: up at 0 % {u[:, 0].mean():.0%}, at "
          f"{a.load:g} % {u[:, 1].mean():.0%}, at both {both.mean():.0%}; ratio of those up at "
          f"both: median {np.median(ratio[both]) if both.any() else float('nan'):.3f}, best "
          f"{ratio[both].min() if both.any() else float('nan'):.3f}")  # fmt: skip
if a.save:  # the children up at both loads of lowest ratio, for experiments/load.py
    kids = np.arange(1, len(genes))
    ratio = per_m[kids, 1] / per_m[kids, 0]
    ok = up[kids].all(1)
    best = kids[ok][np.argsort(ratio[ok])][: a.top]
    for j in best:
        size = a.sizes[(j - 1) // a.mutants]
        path = f"{a.save}/mutant_{j}.npz"
        scalars = {k: v for k, v in meta.items() if np.ndim(v) == 0}
        genome.save(path, genes[j], **scalars, mutant_of=a.genome, mutant_m=size,
                    mutant_seed=a.seed)  # fmt: skip
        print(f"  {path}: m = {size:g}, ratio {per_m[j, 1] / per_m[j, 0]:.3f}, torque/m "
              f"{per_m[j, 0]:.1f} → {per_m[j, 1]:.1f}")  # fmt: skip
