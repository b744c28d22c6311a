"""Fitness problems for the GA: fitness_fn(key, genomes (n, genes)) -> (n,), higher is better.

`sphere` is a cheap, known-optimum check of the GA machinery; `biped` is the paper's task and
lazily imports `tangojax.fitness` (MJX), so nothing heavy loads unless it is used.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np


def sphere_optimum(num_genes: int) -> np.ndarray:
    """A fixed, off-centre optimum inside [0.2, 0.8]^genes (not at 0.5, where U[0,1] starts)."""
    return (0.2 + 0.6 * ((np.arange(num_genes) * 0.6180339887 + 0.3) % 1.0)).astype(np.float32)


def sphere(num_genes: int, optimum=None):
    """-> fitness_fn with fitness = -||x - optimum||^2 (max 0 at the optimum)."""
    opt = jnp.asarray(sphere_optimum(num_genes) if optimum is None else optimum, jnp.float32)
    if opt.shape != (num_genes,):
        raise ValueError(f"optimum must have shape ({num_genes},), got {opt.shape}")

    def fitness_fn(key: jax.Array, genomes: jax.Array) -> jax.Array:
        del key  # deterministic
        return -jnp.sum((genomes - opt) ** 2, axis=-1)

    return fitness_fn


def sphere_select(num_genes: int, optimum=None):
    """-> a `tangojax.champion.SelectFn` that scores candidates by the sphere's own
    (deterministic) fitness."""
    from tangojax import champion

    fitness_fn = sphere(num_genes, optimum)
    return champion.pair(fitness_fn, lambda candidates: fitness_fn(None, candidates))


def _fitness_module():
    try:
        from tangojax import fitness
    except ImportError as e:
        raise ImportError(f"the biped problem needs tangojax.fitness, which failed: {e}") from e
    return fitness


def biped_num_genes() -> int:
    return int(_fitness_module().NUM_GENES)


def biped_eval_config(**overrides):
    """tangojax.fitness.EvalConfig() with `overrides` (None values keep the default).

    Unknown names raise ValueError.
    """
    fitness = _fitness_module()
    base = fitness.EvalConfig()
    fields = {f.name for f in dataclasses.fields(base)}
    changes = {}
    for name, value in overrides.items():
        if value is None:
            continue
        if name not in fields:
            raise ValueError(f"tangojax.fitness.EvalConfig has no field for {name!r}")
        default = getattr(base, name)
        # Keep the field's type (an int field must stay int for a hashable, static config).
        changes[name] = type(default)(value) if isinstance(default, int | float) else value
    return dataclasses.replace(base, **changes)


def eval_config_dict(eval_cfg) -> dict:
    """JSON-able fields of an EvalConfig (for config.json / champion.npz)."""
    out = {}
    for f in dataclasses.fields(eval_cfg):
        v = getattr(eval_cfg, f.name)
        out[f.name] = list(v) if isinstance(v, tuple) else v
    return out


def biped(eval_cfg=None, *, mesh=None, **overrides):
    """-> the paper's fitness_fn (forward/backward push trials, worse of the pair, averaged).

    mesh: devices to split the walks over (`tangojax.shard.make_mesh`); None = one device.
    """
    fitness = _fitness_module()
    if eval_cfg is None:
        eval_cfg = biped_eval_config(**overrides)
    if mesh is None:
        return fitness.make_fitness_fn(eval_cfg)
    return fitness.make_fitness_fn(eval_cfg, mesh=mesh)


def biped_select(eval_cfg, trials: int, seed: int = 0, *, mesh=None):
    """-> the biped's `tangojax.champion.SelectFn`: a generation and the previous one's
    candidates in one batch of walks (`tangojax.fitness.make_select_fn`)."""
    return _fitness_module().make_select_fn(eval_cfg, trials, seed, mesh=mesh)
