"""The GA's operators on arrays (jnp, jittable): mutation, crossover, local tournament
selection, local elitism, breeding one island, ring migration. `tangojax.ga` composes them into
one generation and re-exports the public ones.

Fitness is HIGHER IS BETTER; non-finite fitness counts as -inf (never a parent, never sent).
Axes: one island's genomes ``(pop, genes)`` and fitness ``(pop,)`` (a ring of cells), or all
islands' ``(islands, pop, …)`` for `migrate`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def mutate(key: jax.Array, genomes: jax.Array, m) -> jax.Array:
    """Add U[-m/2, +m/2] to every gene, clip to [0, 1]. Any shape."""
    return _mutate(jax.random.uniform(key, genomes.shape, genomes.dtype), genomes, m)


def _mutate(u: jax.Array, genomes: jax.Array, m) -> jax.Array:
    """mutate given uniforms u in [0, 1) of genomes' shape."""
    m = jnp.asarray(m, genomes.dtype)
    return jnp.clip(genomes + (u - 0.5) * m, 0.0, 1.0)


def crossover(key: jax.Array, a: jax.Array, b: jax.Array, prob=0.5) -> jax.Array:
    """Uniform ("random") crossover: each gene from `b` with probability `prob`, else `a`."""
    return jnp.where(jax.random.uniform(key, a.shape) < prob, b, a)


def valid_fitness(fitness: jax.Array) -> jax.Array:
    """Sanitise: non-finite -> -inf (worst)."""
    fitness = fitness.astype(jnp.float32)
    return jnp.where(jnp.isfinite(fitness), fitness, -jnp.inf)


def _neighbours(pop: int, radius: int) -> jax.Array:
    """(pop, 2r+1) ring indices of each cell's neighbourhood, self in the middle."""
    offsets = jnp.arange(-radius, radius + 1)
    return (jnp.arange(pop)[:, None] + offsets[None, :]) % pop


def select_parents(key: jax.Array, fitness: jax.Array, radius: int, tournament: int) -> jax.Array:
    """Local tournament selection on one island's ring.

    fitness: (pop,). Returns (pop, 2) indices: two parents for each cell, each the fittest of
    `tournament` uniform draws from the cell's neighbourhood. An invalid winner (all drawn
    were -inf) falls back to the neighbourhood's best, then the island's best, so an invalid
    individual is a parent only if the whole island is invalid.
    """
    u = jax.random.uniform(key, (fitness.shape[0], 2, tournament))
    return _select(u, fitness, radius)


def _select(u: jax.Array, fitness: jax.Array, radius: int) -> jax.Array:
    """select_parents given its uniforms u (pop, 2, tournament) in [0, 1)."""
    fitness = valid_fitness(fitness)
    pop = fitness.shape[0]
    nbr = _neighbours(pop, radius)
    width = 2 * radius + 1
    # floor(u * width), not randint: one threefry call instead of two (CPU compile time).
    draws = jnp.minimum((u * width).astype(jnp.int32), width - 1)
    cand = jnp.take_along_axis(nbr[:, None, :], draws, axis=2)  # (pop, 2, t)
    winner = jnp.take_along_axis(cand, jnp.argmax(fitness[cand], axis=2)[..., None], 2)[..., 0]
    local_best = nbr[jnp.arange(pop), jnp.argmax(fitness[nbr], axis=1)]  # (pop,)
    winner = jnp.where(jnp.isfinite(fitness[winner]), winner, local_best[:, None])
    return jnp.where(jnp.isfinite(fitness[winner]), winner, jnp.argmax(fitness))


def local_elites(fitness: jax.Array, radius: int) -> jax.Array:
    """(pop,) bool: cell is the (first) best of its own neighbourhood and valid.

    Ties go to the first cell in ring order, so a flat landscape keeps nobody (evolution
    does not stall) while the island's unique best always survives.
    """
    fitness = valid_fitness(fitness)
    pop = fitness.shape[0]
    nbr = _neighbours(pop, radius)
    first_best = nbr[jnp.arange(pop), jnp.argmax(fitness[nbr], axis=1)]
    return (first_best == jnp.arange(pop)) & jnp.isfinite(fitness)


def breed_island(key, genomes, fitness, m, crossover_prob, cfg) -> jax.Array:
    """One island's next generation: genomes (pop, genes), fitness (pop,) -> (pop, genes).

    cfg: a `tangojax.ga.GAConfig` (tournament, radius, gene probability, elitism).

    Parents by local tournament, uniform crossover, mutation, local elitism. All randomness
    comes from one uniform draw (each threefry call costs CPU compile time).
    """
    pop, genes = genomes.shape
    t = cfg.tournament_size
    sparse = cfg.mutation_gene_prob < 1  # static: the paper's draw stays bit for bit the same
    u = jax.random.uniform(key, (pop, 2 * t + (4 if sparse else 3) * genes), genomes.dtype)
    cuts = [2 * t + k * genes for k in range(1, 4 if sparse else 3)]
    u_sel, u_x, u_mut, u_new, *u_which = jnp.split(u, [2 * t, *cuts], axis=1)
    parents = _select(u_sel.reshape(pop, 2, t), fitness, cfg.neighbourhood_radius)
    child = jnp.where(u_x < crossover_prob, genomes[parents[:, 1]], genomes[parents[:, 0]])
    mutated = _mutate(u_mut, child, m)
    child = jnp.where(u_which[0] < cfg.mutation_gene_prob, mutated, child) if sparse else mutated
    # An island with no valid individual has nothing to inherit: restart it at random.
    child = jnp.where(jnp.any(jnp.isfinite(fitness)), child, u_new)
    if cfg.local_elitism:
        keep = local_elites(fitness, cfg.neighbourhood_radius)
        child = jnp.where(keep[:, None], genomes, child)
    return child


def migrate(genomes: jax.Array, fitness: jax.Array, n: int) -> tuple[jax.Array, jax.Array]:
    """Ring migration: island k's `n` best replace island k+1's `n` worst (copies).

    genomes (islands, pop, genes), fitness (islands, pop). Invalid migrants are not sent.
    """
    if n == 0 or genomes.shape[0] == 1:
        return genomes, fitness
    islands = genomes.shape[0]
    best = jnp.argsort(-fitness, axis=1, stable=True)[:, :n]  # (I, n)
    worst = jnp.argsort(fitness, axis=1, stable=True)[:, :n]
    mig_g = jnp.roll(jnp.take_along_axis(genomes, best[..., None], axis=1), 1, axis=0)
    mig_f = jnp.roll(jnp.take_along_axis(fitness, best, axis=1), 1, axis=0)
    rows = jnp.arange(islands)[:, None]
    ok = jnp.isfinite(mig_f)
    new_g = genomes.at[rows, worst].set(jnp.where(ok[..., None], mig_g, genomes[rows, worst]))
    new_f = fitness.at[rows, worst].set(jnp.where(ok, mig_f, fitness[rows, worst]))
    return new_g, new_f
