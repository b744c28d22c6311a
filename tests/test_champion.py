"""Champion candidates: the k best of a generation, and the best of them by a fixed score."""

import jax.numpy as jnp
import numpy as np

from tangojax import champion


def test_pick_takes_the_k_best_of_all_islands_in_order():
    genomes = jnp.arange(2 * 3 * 2, dtype=jnp.float32).reshape(2, 3, 2)  # (islands, pop, genes)
    fitness = jnp.asarray([[0.1, 0.9, -jnp.inf], [0.5, 0.7, 0.2]])
    c = champion.pick(genomes, fitness, 3, 7)
    np.testing.assert_array_equal(c.fitness, np.float32([0.9, 0.7, 0.5]))
    np.testing.assert_array_equal(c.genomes, [[2, 3], [8, 9], [6, 7]])  # flat rows 1, 4, 3
    assert int(c.generation) == 7


def test_best_skips_candidates_with_a_non_finite_score_or_training_fitness():
    c = champion.Candidates(
        genomes=jnp.asarray([[0.0], [1.0], [2.0], [3.0]]),
        fitness=jnp.asarray([1.0, -jnp.inf, 1.0, 1.0]),
        generation=jnp.asarray(4, jnp.int32),
    )
    # row 1 scores highest but was invalid in training; row 2's score is nan
    genome, score, gen = champion.best(c, jnp.asarray([0.3, 9.0, jnp.nan, 0.5]))
    assert float(genome[0]) == 3.0 and float(score) == 0.5 and int(gen) == 4
    _, score, _ = champion.best(champion.none_yet(1, 4), jnp.zeros(4))
    assert float(score) == -np.inf  # the placeholder before generation 0 never wins


def test_pair_calls_the_fitness_with_the_key_and_the_score_without():
    seen = []

    def fitness_fn(key, genomes):
        seen.append(key)
        return genomes.sum(axis=-1)

    fit, scores = champion.pair(fitness_fn, lambda c: -c.sum(axis=-1))(
        "k", jnp.ones((3, 2)), jnp.full((2, 2), 2.0)
    )
    assert seen == ["k"]
    np.testing.assert_array_equal(fit, [2, 2, 2])
    np.testing.assert_array_equal(scores, [-4, -4])
