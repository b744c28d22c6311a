"""Session 15 probe: equation (2)'s terms for the champion under a load, in "body" and
"unloaded" units (10 s walks at 0.25 m/s, keys 0-3, loads 0/100/200 %), and how much one N·m
of mean torque saved is worth in fitness at each load (-d fitness / d torque).

    python results/probes/units_terms.py results/champion.npz
"""

import sys

import jax
import jax.numpy as jnp
import numpy as np

from tangojax import fitness, genome, sim

g, meta = genome.load(sys.argv[1])
cfg = sim.SimConfig(seconds=10.0, **genome.walk_settings(meta))
pcts, keys = (0.0, 100.0, 200.0), range(4)
load_kg = jnp.array([float(sim.load_kg(g, p)) for p in pcts for _ in keys])
key = jnp.stack([jax.random.PRNGKey(k) for _ in pcts for k in keys])
batch = jax.vmap(lambda k, kg: sim.scenario(g, k, 0.25, load_kg=kg))(key, load_kg)
res = jax.device_get(sim.make_batched_rollout(cfg)(batch)[0])
for units in ("body", "unloaded"):
    t, p, z, x, f = (
        np.asarray(a).reshape(len(pcts), -1) for a in fitness.fitness_terms(res, units)
    )
    fit = np.asarray(fitness.fitness_from_result(res, units)).reshape(len(pcts), -1)
    tau = np.asarray(res.mean_torque_nm).reshape(len(pcts), -1)
    worth = fit / (1 + p) * p / tau  # -d fit / d tau: fit ∝ 1/(1+p), p ∝ tau
    for i, pct in enumerate(pcts):
        print(
            f"{units:8s} {pct:3.0f} %: t {t[i].mean():.2f} s  p {p[i].mean():.3f}  "
            f"z {z[i].mean():.3f}  x {x[i].mean():.3f}  f {f[i].mean():.3f}  "
            f"fitness {fit[i].mean():.3f}  mean torque {tau[i].mean():.1f} N·m  "
            f"worth of 1 N·m {1e3 * worth[i].mean():.2f}e-3"
        )
