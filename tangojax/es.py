"""evosax 0.3 drop-in for the island GA: one evosax algorithm per island, vmapped.

`ga` owns the state, keys, evaluation and bookkeeping; this module only knows evosax: strategy
names, building an algorithm from a `GAConfig`, and the per-island ask / tell. Fitness is
higher-is-better as in `ga`; evosax minimises, so strategies are told the negated fitness.
The search box is [0, 1]^genes: asked samples are clipped into it.

evosax and optax are imported on first use, so the paper GA never loads them.
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import TYPE_CHECKING, Any

import jax
import jax.numpy as jnp

if TYPE_CHECKING:  # ga imports this module: no runtime import back
    from tangojax.ga import GAConfig


@dataclasses.dataclass(frozen=True)
class Algo:
    """An evosax algorithm built for one GAConfig and genome length (static, closed over)."""

    algo: Any  # evosax algorithm instance
    params: Any  # its params, std_init set from cfg.es_std where it has one
    population_based: bool  # init takes a population + fitness, not a mean
    islands: int


def _algorithms() -> dict:
    from evosax.algorithms import algorithms

    return algorithms


def resolve_strategy(name: str) -> str:
    """Canonical evosax name for `name` (case/underscore-insensitive, e.g. OpenES -> Open_ES)."""
    algos = _algorithms()
    norm = lambda s: s.lower().replace("_", "").replace("-", "")  # noqa: E731
    for key, cls in algos.items():
        if name == key or norm(name) in (norm(key), norm(cls.__name__)):
            return key
    raise ValueError(f"unknown strategy {name!r}; use 'paper' or one of: {', '.join(algos)}")


def check_strategy(name: str, pop: int) -> str:
    """Resolve `name` and check it can run here with `pop` per island; ValueError if not."""
    key = resolve_strategy(name)
    cls = _algorithms()[key]
    required = [
        p.name
        for p in list(inspect.signature(cls.__init__).parameters.values())[1:]
        if p.default is inspect.Parameter.empty and p.name not in ("population_size", "solution")
    ]
    if required:
        raise ValueError(f"strategy {key!r} needs extra arguments ({', '.join(required)})")
    if key in ("Open_ES", "SV_Open_ES") and pop % 2:
        raise ValueError(f"pop must be even for strategy {key!r} (antithetic pairs), got {pop}")
    return key


def make_algo(cfg: GAConfig, num_genes: int) -> Algo:
    """Algo for cfg.strategy; search std (constant) and Adam lr from cfg.es_std / cfg.es_lr."""
    import optax
    from evosax.algorithms.population_based.base import PopulationBasedAlgorithm

    key = check_strategy(cfg.strategy, cfg.pop)
    cls = _algorithms()[key]
    kwargs = {}
    sig = inspect.signature(cls.__init__).parameters
    if "std_schedule" in sig:
        kwargs["std_schedule"] = optax.constant_schedule(cfg.es_std)
    if "optimizer" in sig:
        kwargs["optimizer"] = optax.adam(cfg.es_lr)
    algo = cls(population_size=cfg.pop, solution=jnp.zeros(num_genes), **kwargs)
    params = algo.default_params
    if hasattr(params, "std_init"):
        params = params.replace(std_init=cfg.es_std)
    return Algo(algo, params, isinstance(algo, PopulationBasedAlgorithm), cfg.islands)


def init(key: jax.Array, cfg: GAConfig, genomes: jax.Array):
    """evosax state with a leading islands axis, from the initial genomes (islands, pop, genes)."""
    a = make_algo(cfg, genomes.shape[-1])
    keys = jax.random.split(key, a.islands)
    if a.population_based:  # fitness unknown yet: +inf is evosax's worst
        unknown = jnp.full(genomes.shape[:2], jnp.inf)
        return jax.vmap(a.algo.init, (0, 0, 0, None))(keys, genomes, unknown, a.params)
    # Distribution-based: centred on the island's first genome (random, or the seed genome).
    return jax.vmap(a.algo.init, (0, 0, None))(keys, genomes[:, 0], a.params)


def ask(a: Algo, key: jax.Array, es_state) -> tuple[jax.Array, Any]:
    """-> (genomes (islands, pop, genes) clipped to [0, 1], es_state)."""
    keys = jax.random.split(key, a.islands)
    raw, es_state = jax.vmap(a.algo.ask, (0, 0, None))(keys, es_state, a.params)
    return jnp.clip(raw, 0.0, 1.0), es_state


def tell(a: Algo, key: jax.Array, genomes, fitness, es_state) -> tuple[Any, jax.Array]:
    """Update each island with its evaluated genomes and fitness (islands, pop), -inf = invalid.

    -> (es_state, mean search std, nan if the algorithm has none).
    """
    # evosax minimises: tell -fitness; invalid -> just worse than the worst valid.
    loss = -fitness
    finite = jnp.isfinite(loss)
    worst = jnp.max(jnp.where(finite, loss, -jnp.inf), axis=1, keepdims=True)
    loss = jnp.where(finite, loss, jnp.where(jnp.isfinite(worst), worst + 1.0, 0.0))
    # Tell the clipped genomes that were evaluated (Lamarckian repair). Telling the raw
    # samples lets a mean drift out of the box where clipped fitness is flat in that
    # gene, and distribution-based strategies then stall there (seen with CMA-ES).
    keys = jax.random.split(key, a.islands)
    es_state, _ = jax.vmap(a.algo.tell, (0, 0, 0, 0, None))(keys, genomes, loss, es_state, a.params)
    std = jnp.mean(es_state.std) if hasattr(es_state, "std") else jnp.nan
    return es_state, std
