"""Island GA operators, step semantics, and the evosax drop-in (CPU, tiny sizes)."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tangojax import champion, ga, operators, problems

KEY = jax.random.PRNGKey(0)
TRACES = []  # appended only while the shared fitness function is being traced


def _sum_fitness(key, x):
    TRACES.append(1)
    return jnp.sum(x, axis=-1)


# One small config + compiled step shared by several tests (CPU compiles cost seconds).
SHARED_CFG = ga.GAConfig(islands=2, pop=8, migration_interval=3, migrants=1)


@pytest.fixture(scope="module")
def shared_step():
    return ga.make_step(SHARED_CFG, _sum_fitness)


# ----------------------------------------------------------------------------- config


def test_config_defaults_are_the_papers_and_hashable():
    cfg = ga.GAConfig(islands=2, pop=50)
    assert (cfg.islands, cfg.pop, cfg.mutation_init, cfg.strategy) == (2, 50, 0.5, "paper")
    assert hash(cfg) == hash(ga.GAConfig())
    assert {cfg: 1}[ga.GAConfig()] == 1  # usable as a jit static arg / cache key
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.pop = 3


@pytest.mark.parametrize(
    "kw, field",
    [({"pop": 0}, "pop"), ({"islands": 0}, "islands"), ({"migrants": 99}, "migrants"),
     ({"crossover_prob": 1.5}, "crossover_prob"), ({"strategy": "NoSuchES"}, "strategy"),
     ({"strategy": "OpenES", "pop": 5}, "pop")],
)  # fmt: skip
def test_config_rejects_bad_values_naming_the_field(kw, field):
    with pytest.raises(ValueError, match=field):
        ga.GAConfig(**kw)


def test_mutation_schedule_starts_at_m0_and_decays_slowly_to_the_floor():
    cfg = ga.GAConfig(mutation_init=0.5, mutation_final=0.01, mutation_decay_generations=800)
    params = ga.init(KEY, cfg, 3).params
    rate = jax.jit(jax.vmap(ga.mutation_rate, (None, 0, None)), static_argnums=2)
    gens = jnp.asarray([0, 400, 800, 2000])
    exp = rate(params, gens, "exponential")
    np.testing.assert_allclose(exp, [0.5, np.sqrt(0.5 * 0.01), 0.01, 0.01], rtol=1e-5)
    np.testing.assert_allclose(rate(params, gens, "linear"), [0.5, 0.255, 0.01, 0.01], rtol=1e-5)
    assert (np.asarray(rate(params, gens, "constant")) == 0.5).all()
    assert (np.diff(np.asarray(rate(params, jnp.arange(900), "exponential"))) <= 0).all()


# ----------------------------------------------------------------------------- operators


def test_mutation_is_uniform_within_half_m_and_clipped():
    x = jnp.full((4000, 50), 0.5)
    d = np.asarray(ga.mutate(KEY, x, 0.4) - x).ravel()
    assert d.min() >= -0.2 - 1e-6 and d.max() <= 0.2 + 1e-6
    assert d.min() < -0.199 and d.max() > 0.199  # the whole range is used
    assert abs(d.mean()) < 2e-3
    np.testing.assert_allclose(d.var(), 0.4**2 / 12, rtol=0.02)  # variance of U[-m/2, m/2]
    # Near a bound: everything is clipped into [0, 1]; P(x + U[-.25,.25] < 0) = 0.4 at x=0.05.
    y = np.asarray(ga.mutate(KEY, jnp.full((4000, 50), 0.05), 0.5))
    assert y.min() == 0.0 and y.max() <= 0.3 + 1e-6
    assert abs((y == 0.0).mean() - 0.4) < 0.01
    assert np.array_equal(np.asarray(ga.mutate(KEY, x, 0.0)), np.asarray(x))


def test_sparse_mutation_moves_that_share_of_genes_by_the_same_law():
    """GAConfig.mutation_gene_prob p: about p of a child's genes get U[-m/2, m/2], the rest are
    the parent's exactly; p = 1 mutates every gene."""
    genomes, fit = jnp.full((400, 50), 0.5), jnp.zeros(400)
    breed = jax.jit(ga.breed_island, static_argnums=5)
    for p in (0.25, 1.0):
        cfg = ga.GAConfig(pop=400, mutation_gene_prob=p, local_elitism=False)
        d = np.asarray(breed(KEY, genomes, fit, 0.4, 0.5, cfg) - 0.5)
        moved = d[d != 0]
        assert abs(moved.size / d.size - p) < 0.01
        assert np.abs(moved).max() <= 0.2 + 1e-6
        np.testing.assert_allclose(moved.var(), 0.4**2 / 12, rtol=0.03)
    with pytest.raises(ValueError, match="mutation_gene_prob"):
        ga.GAConfig(mutation_gene_prob=0.0)


def test_crossover_mixes_genes_from_both_parents():
    a, b = jnp.zeros((500, 40)), jnp.ones((500, 40))
    c = np.asarray(ga.crossover(KEY, a, b, 0.5))
    assert set(np.unique(c)) == {0.0, 1.0}
    assert abs(c.mean() - 0.5) < 0.02
    assert (c.min(axis=1) == 0).all() and (c.max(axis=1) == 1).all()  # every child is mixed
    assert (np.asarray(ga.crossover(KEY, a, b, 0.0)) == 0).all()
    assert (np.asarray(ga.crossover(KEY, a, b, 1.0)) == 1).all()


def _ring_distance(i, j, pop):
    d = np.abs(i - j) % pop
    return np.minimum(d, pop - d)


def test_selection_is_local_and_prefers_fitter_neighbours():
    pop, r = 50, 3
    fit = jax.random.permutation(KEY, pop).astype(jnp.float32)
    keys = jax.random.split(KEY, 200)
    sel = np.asarray(jax.jit(jax.vmap(lambda k: ga.select_parents(k, fit, r, 2)))(keys))
    cells = np.arange(pop)[None, :, None]
    assert _ring_distance(sel, cells, pop).max() <= r  # mates come from the neighbourhood
    f = np.asarray(fit)
    nbr_mean = np.array([f[(i + np.arange(-r, r + 1)) % pop].mean() for i in range(pop)])
    chosen = f[sel].mean(axis=(0, 2))
    assert (chosen > nbr_mean).mean() > 0.9 and (chosen - nbr_mean).mean() > 2.0
    # A tournament as large as the neighbourhood x 10 (almost) always returns its best.
    big = np.asarray(jax.jit(ga.select_parents, static_argnums=(2, 3))(KEY, fit, r, 70))
    local_best = [(i + np.arange(-r, r + 1))[np.argmax(f[(i + np.arange(-r, r + 1)) % pop])]
                  % pop for i in range(pop)]  # fmt: skip
    assert (big == np.array(local_best)[:, None]).mean() > 0.95


def test_invalid_individuals_are_never_parents():
    pop = 40
    f = np.array(jax.random.normal(KEY, (pop,)))
    f[:12] = np.nan  # a run of invalid cells: some neighbourhoods hold no valid individual
    f[20:25] = -np.inf
    f[30] = np.inf  # treated as invalid too (non-finite)
    keys = jax.random.split(KEY, 50)
    sel = np.asarray(jax.jit(jax.vmap(lambda k: ga.select_parents(k, jnp.asarray(f), 2, 2)))(keys))
    assert np.isfinite(f[sel]).all()


def test_local_elites_keep_the_unique_best_and_nobody_on_a_flat_landscape():
    f = jnp.asarray([0.0, 5.0, 1.0, 2.0, 9.0, 3.0, 0.5, 4.0])
    elites = jax.jit(ga.local_elites, static_argnums=1)
    keep = np.asarray(elites(f, 1))
    assert keep.tolist() == [False, True, False, False, True, False, False, True]
    assert not np.asarray(elites(jnp.zeros(8), 1)).any()
    assert not np.asarray(elites(jnp.full(8, jnp.nan), 1)).any()


def test_migrate_copies_best_to_next_island_replacing_worst():
    islands, pop = 3, 5
    genomes = jnp.arange(islands * pop, dtype=jnp.float32).reshape(islands, pop, 1) / 100
    fitness = jnp.asarray([[1, 5, 3, 2, 4], [9, 8, 7, 6, 10], [0, 2, 1, -jnp.inf, 3.0]])
    g, f = ga.migrate(genomes, fitness, 1)
    g, f = np.asarray(g)[..., 0], np.asarray(f)
    # island 0's best (cell 1) -> island 1's worst (cell 3); 1's best (4) -> 2's worst (3);
    # 2's best (4) -> 0's worst (0).
    assert g[1, 3] == genomes[0, 1, 0] and f[1, 3] == 5
    assert g[2, 3] == genomes[1, 4, 0] and f[2, 3] == 10
    assert g[0, 0] == genomes[2, 4, 0] and f[0, 0] == 3
    assert (g != np.asarray(genomes)[..., 0]).sum() == 3  # nothing else moved
    # An island with nothing valid sends nobody.
    fitness_bad = fitness.at[2].set(-jnp.inf)
    g2, _ = ga.migrate(genomes, fitness_bad, 1)
    assert np.array_equal(np.asarray(g2)[0], np.asarray(genomes)[0])


# ----------------------------------------------------------------------------- step


def test_init_state_shapes_dtypes_and_bounds():
    cfg = ga.GAConfig(islands=3, pop=7)
    s = ga.init(KEY, cfg, 4)
    assert s.genomes.shape == (3, 7, 4) and s.fitness.shape == (3, 7)
    assert s.genomes.dtype == jnp.float32 and s.key.dtype == jnp.uint32
    assert float(s.genomes.min()) >= 0 and float(s.genomes.max()) <= 1
    assert np.isneginf(np.asarray(s.fitness)).all() and float(s.best_fitness) == -np.inf
    assert int(s.generation) == 0
    assert not any(x.weak_type for x in jax.tree.leaves(s))
    # Typed keys are accepted and give the same state.
    s2 = ga.init(jax.random.key(0), cfg, 4)
    assert np.array_equal(s2.genomes, s.genomes)


def test_a_gene_floor_holds_at_init_and_through_breeding_and_nowhere_else():
    """gene_floor (tango.py --body-min) keeps that gene >= its floor; the others range freely."""
    cfg = ga.GAConfig(islands=2, pop=8, mutation_init=0.3, mutation_decay_generations=50,
                      gene_floor=((1, 0.6),))  # fmt: skip
    with pytest.raises(ValueError, match="beyond the 1 genes"):
        ga.init(KEY, cfg, 1)
    state = ga.init(KEY, cfg, 3, seed_genome=jnp.asarray([0.5, 0.1, 0.5]))
    g = np.asarray(state.genomes)
    np.testing.assert_allclose(g[:, 0], [[0.5, 0.6, 0.5]] * 2)  # the seed's copy, floored
    assert g[..., 1].min() >= 0.6 and g[..., 0].min() < 0.5
    assert np.asarray(ga.init(KEY, cfg, 3).genomes)[..., 1].min() >= 0.6  # random init too
    step = ga.make_step(cfg, lambda key, x: -jnp.sum(x, axis=-1))  # pulls every gene to 0
    for _ in range(25):
        state, _ = step(state)
    g = np.asarray(state.genomes)
    assert g[..., 1].min() >= np.float32(0.6) and (g[..., 1] == np.float32(0.6)).any()
    assert g[..., 1].mean() < 0.65  # held at the floor, where the pull toward 0 stops
    assert g[..., [0, 2]].max() < 0.4  # free genes went well below the floor
    assert float(state.best_genome[1]) == np.float32(0.6)
    for bad in (((0, 1.5),), ((-1, 0.2),), ((0, 0.1), (0, 0.2))):
        with pytest.raises(ValueError, match="gene_floor"):
            ga.GAConfig(gene_floor=bad)


def test_a_seeded_population_is_mutated_as_the_ga_mutates():
    """ga.init from a genome: one exact copy per island; the others move about
    mutation_gene_prob of their genes by U[-m/2, m/2] (every gene when it is 1, as before)."""
    seed = jnp.full(50, 0.5)
    for p in (0.1, 1.0):
        cfg = ga.GAConfig(islands=2, pop=1000, mutation_init=0.4, mutation_gene_prob=p)
        g = np.asarray(ga.init(KEY, cfg, 50, seed_genome=seed).genomes)
        np.testing.assert_array_equal(g[:, 0], 0.5)
        d = g[:, 1:] - 0.5
        assert abs((d != 0).mean() - p) < 0.01
        assert np.abs(d).max() <= 0.2 + 1e-6
        np.testing.assert_allclose(d[d != 0].var(), 0.4**2 / 12, rtol=0.03)
    # p = 1 draws what it drew before the gene probability applied (same key, same uniforms), so
    # runs seeded with --mutation-prob 1 start as before; eager vs jit differ by an ulp
    k_genomes = jax.random.split(jax.random.wrap_key_data(KEY), 3)[1]
    want = operators.mutate(k_genomes, jnp.broadcast_to(seed, g.shape), 0.4).at[:, 0].set(seed)
    np.testing.assert_allclose(g, np.asarray(want), rtol=0, atol=6e-8)


def test_a_whole_population_seeds_a_run_unmutated_and_floored():
    """ga.init from an earlier run's population (tango.py --init RUN_DIR, session 49): it goes
    on as it was, but for the gene floor; a shape that is neither a genome nor this run's
    population is refused."""
    cfg = ga.GAConfig(islands=2, pop=4, mutation_init=0.4, gene_floor=((1, 0.6),))
    pop = np.asarray(jax.random.uniform(KEY, (2, 4, 3)), np.float32)
    state = ga.init(KEY, cfg, 3, seed_genome=pop)
    g = np.asarray(state.genomes)
    np.testing.assert_array_equal(g[..., [0, 2]], pop[..., [0, 2]])
    np.testing.assert_array_equal(g[..., 1], np.maximum(pop[..., 1], np.float32(0.6)))
    assert np.isneginf(np.asarray(state.fitness)).all() and int(state.generation) == 0
    with pytest.raises(ValueError, match=r"\(3,\) or a population's \(2, 4, 3\)"):
        ga.init(KEY, cfg, 3, seed_genome=pop[:, :3])


def test_same_seed_same_result_other_seed_differs(shared_step):
    def run(seed):
        s = ga.init(jax.random.PRNGKey(seed), SHARED_CFG, 4)
        for _ in range(6):
            s, _ = shared_step(s)
        return np.asarray(s.genomes)

    assert np.array_equal(run(1), run(1))
    assert not np.array_equal(run(1), run(2))


def test_migration_happens_exactly_at_the_interval(shared_step):
    # No mutation (a pytree tunable: same compiled step): island 0 holds only zeros and can
    # gain a non-zero gene only by migration.
    s = ga.init(KEY, SHARED_CFG, 4)
    s = s.replace(
        genomes=s.genomes.at[0].set(0.0).at[1].set(1.0),
        params=s.params.replace(mutation_init=jnp.float32(0.0)),
    )
    island0_max = []
    for _ in range(8):
        s, m = shared_step(s)
        assert float(m.mutation) == 0.0
        island0_max.append(float(s.genomes[0].max()))
    # Calls 1-3 evaluate generations 0-2 (no migration); call 4 starts from generation 3,
    # the first multiple of the interval (3): the migrant (all ones, the fittest) arrives
    # and, as its neighbourhood's best, survives.
    assert island0_max[:3] == [0.0, 0.0, 0.0]
    assert island0_max[3] == 1.0
    assert (np.asarray(s.genomes[0]) == 1.0).all(axis=1).any()


def test_step_compiles_once_and_keeps_dtypes(shared_step):
    s0 = ga.init(KEY, SHARED_CFG, 4)
    s1, _ = shared_step(s0)
    s2, _ = shared_step(s1)
    shared_step(s2)
    # Other tests used the same step with other states/params: still one trace, one compile.
    assert len(TRACES) == 1
    if hasattr(shared_step, "_cache_size"):
        assert shared_step._cache_size() == 1
    sig = [(x.shape, x.dtype, x.weak_type) for x in jax.tree.leaves(s0)]
    assert sig == [(x.shape, x.dtype, x.weak_type) for x in jax.tree.leaves(s2)]


def test_nan_individuals_never_become_best_and_dead_islands_restart():
    # Genomes with x0 > 0.5 would be the fittest but evaluate to NaN / inf: they must lose.
    def fit(key, x):
        f = jnp.sum(x, axis=-1)
        f = jnp.where(x[:, 0] > 0.5, jnp.nan, f)
        return jnp.where(x[:, 1] > 0.9, jnp.inf, f)

    cfg = ga.GAConfig(islands=2, pop=10)
    step = ga.make_step(cfg, fit)
    s = ga.init(KEY, cfg, 4)
    # Generation 0: everyone invalid -> nothing is best, mean undefined.
    s = s.replace(genomes=s.genomes.at[:, :, 0].set(1.0))
    s, m = step(s)
    assert float(s.best_fitness) == -np.inf and int(s.best_generation) == -1
    assert int(m.num_invalid) == 20 and np.isnan(float(m.mean_fitness))
    invalid = []
    for _ in range(25):
        s, m = step(s)  # the dead islands restart from random genomes, then evolve
        invalid.append(int(m.num_invalid))
        assert float(s.best_genome[0]) <= 0.5 and float(s.best_genome[1]) <= 0.9
        assert np.isfinite(float(s.best_fitness)) and np.isfinite(float(m.best_fitness))
        assert 0 <= float(s.genomes.min()) and float(s.genomes.max()) <= 1
    assert invalid[0] < 20 and max(invalid) > 0
    assert float(s.best_fitness) > 2.0  # still optimises the valid region (max 0.5+0.9+2)


def test_paper_ga_solves_a_shifted_20d_sphere():
    genes = 20
    cfg = ga.GAConfig(islands=2, pop=50, mutation_decay_generations=200, mutation_final=0.005)
    step = ga.make_step(cfg, problems.sphere(genes))
    s = ga.init(KEY, cfg, genes)
    best = []
    for _ in range(200):
        s, m = step(s)
        best.append(float(m.best_so_far))
    assert best[0] < -0.5  # a random start is far from the optimum
    assert best[-1] > -1e-3
    assert all(b1 >= b0 for b0, b1 in zip(best, best[1:], strict=False))  # best-so-far monotone
    np.testing.assert_allclose(s.best_genome, problems.sphere_optimum(genes), atol=0.03)


# ----------------------------------------------------------------------------- champion


def _lucky(key, x):
    # a generation's luck, the same for all its genomes, as a generation's shared load draws
    return -jnp.sum((x - 0.3) ** 2, axis=-1) + 5.0 * jax.random.uniform(key)


def _fair(x):
    return -jnp.sum((x - 0.3) ** 2, axis=-1)


def test_champion_is_the_best_candidate_by_the_fixed_score_one_generation_late():
    cfg = ga.GAConfig(islands=2, pop=8, select_top=3)
    step = ga.make_step(cfg, _lucky, select_fn=champion.pair(_lucky, _fair))
    plain_cfg = dataclasses.replace(cfg, select_top=0)
    plain = ga.make_step(plain_cfg, _lucky)
    s, p = ga.init(KEY, cfg, 4), ga.init(KEY, plain_cfg, 4)
    assert s.candidates.genomes.shape == (3, 4) and p.candidates is None
    running, waiting = -np.inf, None
    for gen in range(12):
        s, m = step(s)
        p, mp = plain(p)
        if waiting is None:  # generation 0 scores the placeholder: nothing
            assert float(m.selected) == -np.inf and float(s.best_fitness) == -np.inf
        else:  # the previous generation's top 3 by training fitness, scored by _fair now
            want = np.max(np.asarray(_fair(waiting)))
            np.testing.assert_allclose(float(m.selected), want, rtol=1e-6)
            running = max(running, float(m.selected))
            assert float(m.best_so_far) == float(s.best_fitness) == running
            np.testing.assert_allclose(float(_fair(s.best_genome)), running, rtol=1e-6)
            assert int(s.best_generation) <= gen - 1
        fit = np.asarray(s.fitness).reshape(-1)
        waiting = np.asarray(s.genomes).reshape(-1, 4)[np.argsort(-fit)[:3]]
        np.testing.assert_array_equal(np.asarray(s.candidates.genomes), waiting)
        assert int(s.candidates.generation) == gen and np.isnan(float(mp.selected))
    # without selection the champion's score includes its generation's luck (up to +5)
    assert float(p.best_fitness) > float(_fair(p.best_genome)) + 1.0
    assert float(s.best_fitness) < 0.0  # with it, the champion's score is the fair one


def test_a_candidate_with_a_non_finite_score_or_fitness_never_becomes_champion():
    def fit(key, x):  # training drives x0 down; x1 > 0.9 is invalid in training
        return jnp.where(x[:, 1] > 0.9, jnp.nan, -jnp.sum(x, axis=-1))

    def score(x):  # nan while x0 > 0.4; otherwise prefers x1 high (invalid in training)
        return jnp.where(x[:, 0] > 0.4, jnp.nan, x[:, 1])

    cfg = ga.GAConfig(islands=1, pop=8, select_top=8)
    step = ga.make_step(cfg, fit, select_fn=champion.pair(fit, score))
    s = ga.init(KEY, cfg, 3)
    s = s.replace(genomes=s.genomes.at[0, :, 0].set(1.0))  # every candidate scores nan
    for _ in range(2):
        s, m = step(s)
        assert float(s.best_fitness) == -np.inf and int(s.best_generation) == -1
    for _ in range(12):  # candidates become valid; the champion stays valid in both
        s, m = step(s)
        if np.isfinite(float(s.best_fitness)):
            assert float(s.best_genome[0]) <= 0.4 and float(s.best_genome[1]) <= 0.9
    assert np.isfinite(float(s.best_fitness))


def test_selection_needs_a_select_fn_exactly_when_select_top_is_set():
    with pytest.raises(ValueError, match="select_fn"):
        ga.make_step(ga.GAConfig(select_top=2), _lucky)
    with pytest.raises(ValueError, match="select_fn"):
        ga.make_step(ga.GAConfig(), _lucky, select_fn=champion.pair(_lucky, _fair))
    with pytest.raises(ValueError, match="select_top"):
        ga.GAConfig(islands=2, pop=4, select_top=9)


# ----------------------------------------------------------------------------- evosax


def test_strategy_names_resolve():
    assert ga.resolve_strategy("OpenES") == "Open_ES"
    assert ga.resolve_strategy("cma_es") == "CMA_ES"
    assert ga.resolve_strategy("SimpleGA") == "SimpleGA"
    with pytest.raises(ValueError, match="unknown strategy"):
        ga.resolve_strategy("NoSuchES")
    with pytest.raises(ValueError, match="sampling_fn"):  # needs an argument we cannot guess
        ga.check_strategy("RandomSearch", 10)


@pytest.mark.parametrize("strategy", ["SimpleGA", "CMA_ES", "OpenES"])
def test_evosax_strategies_run_per_island_and_improve_the_sphere(strategy):
    genes, islands, pop = 8, 2, 16
    cfg = ga.GAConfig(islands=islands, pop=pop, strategy=strategy)
    step = ga.make_step(cfg, problems.sphere(genes))
    s = ga.init(KEY, cfg, genes)
    # Every leaf of the evosax state carries the islands axis: one algorithm per island.
    assert all(x.shape[0] == islands for x in jax.tree.leaves(s.es_state))
    s, m0 = step(s)
    first = float(m0.best_fitness)
    for _ in range(59):
        s, m = step(s)
    assert s.genomes.shape == (islands, pop, genes) and s.fitness.shape == (islands, pop)
    assert 0 <= float(s.genomes.min()) and float(s.genomes.max()) <= 1
    assert float(s.best_fitness) > first + 0.5 * abs(first)  # at least halves the error
    assert float(s.best_fitness) == float(jnp.max(s.best_fitness))
    if hasattr(s.es_state, "mean"):  # islands search independently
        assert not np.allclose(s.es_state.mean[0], s.es_state.mean[1])
    if hasattr(step, "_cache_size"):
        assert step._cache_size() == 1
