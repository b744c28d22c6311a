"""Island, geographically distributed GA of the paper (§3); `strategy` swaps in evosax (`es`).

Fitness is HIGHER IS BETTER everywhere in this module. Non-finite fitness (NaN, ±inf) counts as
-inf: the worst possible, never a parent, never the best-so-far.

Array axes: genomes ``(islands, pop, genes)`` in [0, 1], fitness ``(islands, pop)``. Inside an
island the ``pop`` axis is a ring: cell ``i`` mates only within ``i-r .. i+r`` (mod pop) and its
offspring takes cell ``i`` (Collins & Jefferson's local mating; the paper cites this family of
"geographically distributed" GAs). Islands form a ring too and exchange migrants.

Usage: ``state = init(key, cfg, num_genes); step = make_step(cfg, fitness_fn);
state, metrics = step(state)`` with ``fitness_fn(key, (n, genes)) -> (n,)``.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct
from jax import lax

from tangojax import champion, es
from tangojax.es import check_strategy as check_strategy  # re-exported (public API)
from tangojax.es import resolve_strategy as resolve_strategy
from tangojax.operators import breed_island as breed_island  # re-exported (public API)
from tangojax.operators import crossover as crossover
from tangojax.operators import local_elites as local_elites
from tangojax.operators import migrate as migrate
from tangojax.operators import mutate as mutate
from tangojax.operators import select_parents as select_parents
from tangojax.operators import valid_fitness

FitnessFn = Callable[[jax.Array, jax.Array], jax.Array]

PAPER = "paper"
SCHEDULES = ("exponential", "linear", "constant")
_AT_LEAST_1 = ("islands", "pop", "tournament_size", "migration_interval")
_AT_LEAST_0 = ("neighbourhood_radius", "migrants", "mutation_decay_generations", "select_top")
_FLOATS = ("mutation_init", "mutation_final", "es_std", "es_lr")


@dataclasses.dataclass(frozen=True)
class GAConfig:
    """Static GA settings (hashable: usable as a jit static argument).

    Defaults are the paper's where it gives them (2 islands x 50, m0 = 0.5 lowered slowly,
    uniform random crossover); the rest are conventional choices for a distributed GA.
    """

    islands: int = 2
    pop: int = 50
    strategy: str = PAPER  # "paper" or an evosax 0.3 algorithm name (e.g. "CMA_ES")
    # Mutation m: every gene of every child gets U[-m/2, +m/2]; m decays from init to final
    # over decay_generations (exponential = geometric interpolation), then stays at final.
    mutation_init: float = 0.5
    mutation_final: float = 0.01
    mutation_decay_generations: int = 800
    mutation_schedule: str = "exponential"
    # Chance that a child's gene is mutated at all (1 = every gene, the paper). Below 1 the
    # GA can take a large step in one gene without every other gene moving too: a coordinate
    # move that all-gene mutation of the same size almost never makes (results/EVOLUTION.md).
    mutation_gene_prob: float = 1.0
    crossover_prob: float = 0.5  # per-gene probability of taking the second parent's gene
    neighbourhood_radius: int = 3  # mates come from the 2r+1 cells around the child's cell
    tournament_size: int = 2  # parents = fittest of this many random neighbours
    local_elitism: bool = True  # the best of each neighbourhood survives unchanged
    migration_interval: int = 10  # generations between migrations (ring of islands)
    migrants: int = 1  # best individuals copied to the next island, replacing its worst
    es_std: float = 0.1  # evosax only: initial/constant search std, if the algorithm has one
    es_lr: float = 0.05  # evosax only: Adam learning rate, if the algorithm takes an optimizer
    # k > 0: the champion is the best of each generation's k best by a fixed-scenario score
    # (`tangojax.champion`; make_step then needs a select_fn); 0 = the best score (the paper)
    select_top: int = 0
    # ((gene index, lowest value in [0, 1]), ...): genes held at or above a floor at init and
    # after every breeding or ask, to search a narrower range of a parameter (e.g. a body
    # heavier in the torso, as §5.3's); () = the whole [0, 1] (the paper)
    gene_floor: tuple = ()

    def __post_init__(self):
        # JSON (config.json, checkpoints) gives lists back: keep the field hashable
        floor = tuple((int(i), float(v)) for i, v in self.gene_floor)
        object.__setattr__(self, "gene_floor", floor)
        for i, v in floor:
            if i < 0 or not 0.0 <= v <= 1.0:
                raise ValueError(f"gene_floor needs index >= 0 and value in [0, 1], got {(i, v)}")
        if len({i for i, _ in floor}) != len(floor):
            raise ValueError(f"gene_floor names a gene twice, got {floor}")
        rules = [(n, "must be >= 1", lambda v: v >= 1) for n in _AT_LEAST_1]
        rules += [(n, "must be >= 0", lambda v: v >= 0) for n in _AT_LEAST_0]
        rules += [(n, "must be finite and >= 0", lambda v: 0 <= v < float("inf")) for n in _FLOATS]
        rules += [("crossover_prob", "must be in [0, 1]", lambda v: 0 <= v <= 1),
                  ("mutation_gene_prob", "must be in (0, 1]", lambda v: 0 < v <= 1),
                  ("migrants", f"must be <= pop ({self.pop})", lambda v: v <= self.pop),
                  ("select_top", f"must be <= islands * pop ({self.islands * self.pop})",
                   lambda v: v <= self.islands * self.pop),
                  ("mutation_schedule", f"must be one of {SCHEDULES}", SCHEDULES.__contains__),
                  ("mutation_final", "must be > 0 for the exponential schedule",
                   lambda v: v > 0 or self.mutation_schedule != "exponential")]  # fmt: skip
        for name, why, ok in rules:
            if not ok(getattr(self, name)):
                raise ValueError(f"{name} {why}, got {getattr(self, name)!r}")
        if self.strategy != PAPER:
            check_strategy(self.strategy, self.pop)


@struct.dataclass
class GAParams:
    """Tunable GA values as pytree leaves (vmappable / changeable without recompiling)."""

    mutation_init: jax.Array
    mutation_final: jax.Array
    mutation_decay_generations: jax.Array
    crossover_prob: jax.Array


@struct.dataclass
class GAState:
    """Everything a generation needs; a pure pytree (checkpointable, scan carry)."""

    genomes: jax.Array  # (islands, pop, genes) float32 in [0, 1]
    fitness: jax.Array  # (islands, pop) float32 of `genomes`; -inf = not evaluated / invalid
    best_genome: jax.Array  # (genes,) best ever evaluated (by the selection score if select_top)
    best_fitness: jax.Array  # () float32, -inf until something valid was seen (ditto)
    best_generation: jax.Array  # () int32 generation that produced best_genome, -1 if none
    generation: jax.Array  # () int32 number of generations evaluated so far
    key: jax.Array  # (2,) uint32 raw PRNG key data (orbax-friendly)
    params: GAParams
    es_state: Any = None  # evosax state with a leading islands axis; None in paper mode
    candidates: Any = None  # champion.Candidates waiting to be scored; None if select_top 0


@struct.dataclass
class Metrics:
    """Per-generation scalars (stacked along a leading axis by evolve's scan)."""

    generation: jax.Array  # int32 index of the generation just evaluated (0-based)
    best_fitness: jax.Array  # float32 best in this generation (-inf if none valid)
    mean_fitness: jax.Array  # float32 mean over valid individuals (nan if none)
    best_so_far: jax.Array  # float32 the champion's score (its selection score if select_top)
    mutation: jax.Array  # float32 m used to breed this generation (es std in evosax mode)
    num_invalid: jax.Array  # int32 individuals with non-finite fitness
    selected: jax.Array  # float32 best score of the candidates scored now (nan if select_top 0)

    @staticmethod
    def empty() -> Metrics:
        """Placeholder with exactly the dtypes `step` returns (for skipped scan iterations)."""
        i, f = jnp.asarray(-1, jnp.int32), jnp.asarray(jnp.nan, jnp.float32)
        return Metrics(i, f, f, f, f, i, f)


def mutation_rate(params: GAParams, generation, schedule: str) -> jax.Array:
    """Mutation m at `generation` (the paper: 0.5 at the start, lowered slowly)."""
    m0, m1 = params.mutation_init, params.mutation_final
    frac = jnp.clip(generation / jnp.maximum(params.mutation_decay_generations, 1.0), 0.0, 1.0)
    if schedule == "constant":
        return m0
    if schedule == "linear":
        return m0 + (m1 - m0) * frac
    # Geometric interpolation; guarded so m0 = 0 gives 0, not nan.
    ratio = jnp.where(m0 > 0, m1 / jnp.where(m0 > 0, m0, 1.0), 0.0)
    return jnp.where(m0 > 0, m0 * ratio**frac, 0.0).astype(jnp.float32)


def apply_floor(genomes: jax.Array, cfg: GAConfig) -> jax.Array:
    """Raise each `cfg.gene_floor` gene of genomes (..., genes) to its floor; others unchanged."""
    for i, v in cfg.gene_floor:
        genomes = genomes.at[..., i].max(jnp.asarray(v, genomes.dtype))
    return genomes


def _strong(tree):
    """Drop weak types so init, step output and restored checkpoints share one jit cache key."""
    return jax.tree.map(lambda x: jnp.asarray(x, dtype=jnp.asarray(x).dtype), tree)


def _raw_key(key) -> jax.Array:
    if jnp.issubdtype(jnp.asarray(key).dtype, jax.dtypes.prng_key):
        return jax.random.key_data(key)
    return jnp.asarray(key, jnp.uint32)


def init(key: jax.Array, cfg: GAConfig, num_genes: int, seed_genome=None) -> GAState:
    """Random genomes U[0,1]^genes, fitness -inf, generation 0. `key`: raw or typed.

    With `seed_genome` (num_genes,), the population starts as that genome mutated once as the GA
    mutates, m = cfg.mutation_init on each gene with probability cfg.mutation_gene_prob (one
    exact copy per island), e.g. to start from a hand-set design or an evolved champion. With
    a whole population (islands, pop, num_genes), e.g. an earlier run's latest
    (`checkpoint.restore_population`), it starts as that population, unmutated.
    Genes below a `cfg.gene_floor` start at the floor, the seed's copies included.
    """
    if any(i >= num_genes for i, _ in cfg.gene_floor):
        raise ValueError(f"gene_floor names a gene beyond the {num_genes} genes: {cfg.gene_floor}")
    if seed_genome is None:
        return _init(_raw_key(key), cfg, num_genes, None)
    seed = jnp.asarray(seed_genome, jnp.float32)
    whole = (cfg.islands, cfg.pop, num_genes)
    if seed.shape not in ((num_genes,), whole):
        raise ValueError(f"seed_genome must have shape ({num_genes},) or a population's "
                         f"{whole}, got {seed.shape}")  # fmt: skip
    return _init(_raw_key(key), cfg, num_genes, seed)


@functools.partial(jax.jit, static_argnums=(1, 2))
def _init(key: jax.Array, cfg: GAConfig, num_genes: int, seed_genome) -> GAState:
    k_state, k_genomes, k_es = jax.random.split(jax.random.wrap_key_data(key), 3)
    shape = (cfg.islands, cfg.pop, num_genes)
    if seed_genome is None:
        genomes = jax.random.uniform(k_genomes, shape, jnp.float32)
    elif seed_genome.shape == shape:  # static: a whole population goes on as it was
        genomes = seed_genome
    else:
        base = jnp.broadcast_to(seed_genome, shape)
        genomes = mutate(k_genomes, base, cfg.mutation_init)
        # as the GA mutates: with every gene moved, 7 % of climb 4's kin carried 200 %, not 49 %
        if cfg.mutation_gene_prob < 1:
            pick = jax.random.uniform(jax.random.fold_in(k_genomes, 1), shape)
            genomes = jnp.where(pick < cfg.mutation_gene_prob, genomes, base)
        genomes = genomes.at[:, 0].set(seed_genome)
    genomes = apply_floor(genomes, cfg)
    es_state = None if cfg.strategy == PAPER else es.init(k_es, cfg, genomes)
    f32 = jnp.float32
    state = GAState(
        genomes=genomes,
        fitness=jnp.full((cfg.islands, cfg.pop), -jnp.inf, f32),
        best_genome=jnp.full((num_genes,), 0.5, f32),
        best_fitness=jnp.asarray(-jnp.inf, f32),
        best_generation=jnp.asarray(-1, jnp.int32),
        generation=jnp.asarray(0, jnp.int32),
        key=jax.random.key_data(k_state),
        params=GAParams(
            mutation_init=jnp.asarray(cfg.mutation_init, f32),
            mutation_final=jnp.asarray(cfg.mutation_final, f32),
            mutation_decay_generations=jnp.asarray(cfg.mutation_decay_generations, f32),
            crossover_prob=jnp.asarray(cfg.crossover_prob, f32),
        ),
        es_state=es_state,
        candidates=champion.none_yet(num_genes, cfg.select_top) if cfg.select_top else None,
    )
    return _strong(state)


def _evaluate(fitness_fn: FitnessFn, key, genomes: jax.Array, candidates, select_fn):
    """fitness_fn on all islands at once: (islands, pop, genes) -> sanitised (islands, pop),
    and with a select_fn the scores of `candidates` from the same call (else None)."""
    islands, pop, genes = genomes.shape
    flat = genomes.reshape(islands * pop, genes)
    scores = None
    if select_fn is None:
        fit = fitness_fn(key, flat)
    else:
        fit, scores = select_fn(key, flat, candidates.genomes)
    return valid_fitness(jnp.reshape(fit, (islands, pop))), scores


def _finish(state: GAState, genomes, fitness, key, m, scores=None) -> tuple[GAState, Metrics]:
    """Record an evaluated generation: best-so-far, counters, metrics.

    scores: None (the champion is the best fitness ever), or those of state.candidates: then
    the champion is the best candidate by score, and this generation's top k wait their turn.
    """
    flat = fitness.reshape(-1)
    i = jnp.argmax(flat)
    if scores is None:
        cand, score, cand_gen = genomes.reshape(-1, genomes.shape[-1])[i], flat[i], state.generation
        waiting = None
    else:
        cand, score, cand_gen = champion.best(state.candidates, scores)
        k = state.candidates.fitness.shape[0]
        waiting = champion.pick(genomes, fitness, k, state.generation)
    better = score > state.best_fitness  # strict: -inf never replaces anything
    valid = jnp.isfinite(flat)
    n_valid = jnp.sum(valid)
    mean = jnp.sum(jnp.where(valid, flat, 0.0)) / n_valid  # nan when none valid
    new = state.replace(
        genomes=genomes,
        fitness=fitness,
        best_genome=jnp.where(better, cand, state.best_genome),
        best_fitness=jnp.where(better, score, state.best_fitness),
        best_generation=jnp.where(better, cand_gen, state.best_generation),
        generation=state.generation + 1,
        key=jax.random.key_data(key),
        candidates=waiting,
    )
    metrics = Metrics(
        generation=state.generation,
        best_fitness=flat[i],
        mean_fitness=mean.astype(jnp.float32),
        best_so_far=new.best_fitness,
        mutation=jnp.asarray(m, jnp.float32),
        num_invalid=(flat.size - n_valid).astype(jnp.int32),
        selected=jnp.asarray(jnp.nan if scores is None else score, jnp.float32),
    )
    return _strong(new), _strong(metrics)


def _paper_step(cfg: GAConfig, fitness_fn: FitnessFn, select_fn=None):
    def step(state: GAState) -> tuple[GAState, Metrics]:
        key, k_breed, k_eval = jax.random.split(jax.random.wrap_key_data(state.key), 3)
        gen = state.generation
        m = mutation_rate(state.params, gen, cfg.mutation_schedule)

        def breed(_):
            genomes, fitness = state.genomes, state.fitness
            mg, mf = migrate(genomes, fitness, cfg.migrants)
            due = gen % cfg.migration_interval == 0
            genomes, fitness = jnp.where(due, mg, genomes), jnp.where(due, mf, fitness)
            keys = jax.random.split(k_breed, cfg.islands)
            fn = jax.vmap(functools.partial(breed_island, cfg=cfg), (0, 0, 0, None, None))
            return fn(keys, genomes, fitness, m, state.params.crossover_prob)

        # Generation 0 evaluates the random initial population; later ones breed first.
        genomes = apply_floor(lax.cond(gen > 0, breed, lambda _: state.genomes, None), cfg)
        fitness, scores = _evaluate(fitness_fn, k_eval, genomes, state.candidates, select_fn)
        return _finish(state, genomes, fitness, key, m, scores)

    return step


def _es_step(cfg: GAConfig, fitness_fn: FitnessFn, num_genes: int, select_fn=None):
    algo = es.make_algo(cfg, num_genes)

    def step(state: GAState) -> tuple[GAState, Metrics]:
        key, k_ask, k_eval, k_tell = jax.random.split(jax.random.wrap_key_data(state.key), 4)
        genomes, es_state = es.ask(algo, k_ask, state.es_state)
        genomes = apply_floor(genomes, cfg)
        fitness, scores = _evaluate(fitness_fn, k_eval, genomes, state.candidates, select_fn)
        es_state, std = es.tell(algo, k_tell, genomes, fitness, es_state)
        return _finish(state.replace(es_state=es_state), genomes, fitness, key, std, scores)

    return step


def make_step(cfg: GAConfig, fitness_fn: FitnessFn, *, jit: bool = True, select_fn=None):
    """-> step(state) -> (state, Metrics): evaluate + select + breed, one compiled call.

    fitness_fn(key, genomes) maps (islands*pop, genes) -> (islands*pop,), higher is better.
    select_fn: a `champion.SelectFn`, required iff cfg.select_top > 0; it then evaluates the
    generation in fitness_fn's place, together with the previous generation's candidates.
    With jit=False the raw traceable function is returned (for lax.scan in evolve).
    """
    if (cfg.select_top > 0) != (select_fn is not None):
        raise ValueError(f"select_top = {cfg.select_top} needs a select_fn exactly when it is > 0")
    if cfg.strategy == PAPER:
        step = _paper_step(cfg, fitness_fn, select_fn)
    else:
        # num_genes is only known from the state: build the evosax algorithm lazily, once.
        built = {}

        def step(state):
            g = state.genomes.shape[-1]
            if g not in built:
                built[g] = _es_step(cfg, fitness_fn, g, select_fn)
            return built[g](state)

    return jax.jit(step) if jit else step
