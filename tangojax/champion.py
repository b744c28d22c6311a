"""Champion selection on one fixed scenario set (optional; the paper keeps the best score).

Higher is better. The GA compares the individuals of one generation fairly: they all walk the
same draws of speed, load and noise (`fitness.trial_scenarios`). But those draws change from
generation to generation, so "the best score of any generation" favours a generation whose
draws were easy (light loads, gentle speeds). With `GAConfig.select_top = k > 0`, each
generation's k best by training fitness are scored again by a `select_fn` that always walks the
same scenarios (a fixed key), and the champion (`GAState.best_genome`) is the best by THAT
score: every candidate of every generation meets the same test.

`select_fn(genomes (k, genes)) -> (k,)` must be deterministic; `fitness.make_select_fn` builds
the biped's, `problems.sphere_select` a cheap one for tests.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
from jax import lax

SelectFn = Callable[[jax.Array], jax.Array]


def candidate(select_fn: SelectFn, k: int, genomes: jax.Array, fitness: jax.Array):
    """-> (genome (genes,), score ()) of the best of the generation's top k, by `select_fn`.

    genomes (islands, pop, genes), fitness (islands, pop). A candidate whose training fitness
    or selection score is not finite scores -inf, so it can never become the champion.
    """
    flat_g = genomes.reshape(-1, genomes.shape[-1])
    flat_f = fitness.reshape(-1)
    k = min(k, flat_f.shape[0])
    top_f, idx = lax.top_k(flat_f, k)
    cand = flat_g[idx]
    score = jnp.asarray(select_fn(cand), jnp.float32).reshape(k)
    score = jnp.where(jnp.isfinite(top_f) & jnp.isfinite(score), score, -jnp.inf)
    j = jnp.argmax(score)
    return cand[j], score[j]
