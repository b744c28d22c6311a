"""Champion selection on one fixed scenario set (optional; the paper keeps the best score).

Higher is better. The GA compares the individuals of one generation fairly: they all walk the
same draws of speed, load and noise (`trials.scenarios`). But those draws change from
generation to generation, so "the best score of any generation" favours a generation whose
draws were easy (light loads, gentle speeds). With `GAConfig.select_top = k > 0`, each
generation's k best by training fitness become candidates; they walk the SAME scenarios (one
fixed key) whenever they are scored, and the champion (`GAState.best_genome`) is the best
candidate by that score.

A generation's candidates are scored during the NEXT generation's evaluation, in the same call
(`SelectFn`): on a GPU a step's time grows little with the batch at these sizes (BENCHMARKS.md),
so a second, small batch would likely cost nearly a whole generation's time (inferred, not
measured). So the champion lags one generation: the last candidates are scored on resume.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
from flax import struct
from jax import lax

# select_fn(key, genomes (n, genes), candidates (k, genes)) -> (fitness (n,), scores (k,)):
# fitness as fitness_fn(key, genomes) gives it; scores on the fixed scenarios (key-free)
SelectFn = Callable[[jax.Array, jax.Array, jax.Array], tuple[jax.Array, jax.Array]]


@struct.dataclass
class Candidates:
    """One generation's k best by training fitness, waiting to be scored (`GAState`)."""

    genomes: jax.Array  # (k, genes)
    fitness: jax.Array  # (k,) float32 training fitness; -inf = invalid, never a champion
    generation: jax.Array  # () int32 the generation they come from


def none_yet(num_genes: int, k: int) -> Candidates:
    """Placeholder before generation 0: k all-invalid rows."""
    return Candidates(
        genomes=jnp.full((k, num_genes), 0.5, jnp.float32),
        fitness=jnp.full((k,), -jnp.inf, jnp.float32),
        generation=jnp.asarray(-1, jnp.int32),
    )


def pick(genomes: jax.Array, fitness: jax.Array, k: int, generation) -> Candidates:
    """The k best of genomes (islands, pop, genes) by fitness (islands, pop)."""
    fit, idx = lax.top_k(fitness.reshape(-1), k)
    return Candidates(
        genomes=genomes.reshape(-1, genomes.shape[-1])[idx],
        fitness=fit,
        generation=jnp.asarray(generation, jnp.int32),
    )


def best(c: Candidates, scores: jax.Array):
    """-> (genome, score, generation) of the best-scoring valid candidate; score -inf if none.

    A candidate whose training fitness or score is not finite scores -inf."""
    scores = jnp.asarray(scores, jnp.float32).reshape(c.fitness.shape)
    scores = jnp.where(jnp.isfinite(c.fitness) & jnp.isfinite(scores), scores, -jnp.inf)
    j = jnp.argmax(scores)
    return c.genomes[j], scores[j], c.generation


def pair(fitness_fn, score_fn) -> SelectFn:
    """A `SelectFn` from `fitness_fn(key, genomes)` and a deterministic `score_fn(candidates)`,
    called one after the other (for problems without one fused batch: the sphere, tests)."""

    def select_fn(key, genomes, candidates):
        return fitness_fn(key, genomes), score_fn(candidates)

    return select_fn
