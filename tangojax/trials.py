"""The trials of one evaluation (§5.1 steps 1–5): which are standing, heavy or fast, their push
targets, loads and lengths, laid out as ONE flat batch of scenarios for `sim.rollout`.

Axes: the flat batch is (individual, trial, direction) in that order, direction 0 forward and 1
backward. Every individual meets the same trials (common random numbers). `cfg` is a
`fitness.EvalConfig`; this module reads its fields and never imports `fitness`, which calls it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp

from tangojax import sim

if TYPE_CHECKING:
    from tangojax.fitness import EvalConfig


def heavy_trials_mask(cfg: EvalConfig) -> jax.Array:
    """(trials,) bool: the heavy trials (`EvalConfig.heavy_trials`, the last ones)."""
    return jnp.arange(cfg.trials) >= cfg.trials - cfg.heavy_trials


def fast_trials_mask(cfg: EvalConfig) -> jax.Array:
    """(trials,) bool: the fast trials (`EvalConfig.fast_trials`, after the standing ones)."""
    i = jnp.arange(cfg.trials)
    return (i >= cfg.standing_trials) & (i < cfg.standing_trials + cfg.fast_trials)


def fast_speeds_m_s(cfg: EvalConfig) -> jax.Array:
    """(trials,) push target of each fast trial, m/s (0 elsewhere): `fast_speed_m_s` (or
    `max_speed_m_s`), or evenly from `fast_min_speed_m_s` up to it."""
    top = cfg.fast_top_speed_m_s()
    lo = (cfg.fast_min_speed_m_s or top) if cfg.fast_trials > 1 else top
    j = jnp.arange(cfg.trials) - cfg.standing_trials  # the j-th fast trial
    v = lo + (top - lo) * j / max(cfg.fast_trials - 1, 1)  # lo == top: exactly top
    return jnp.where(fast_trials_mask(cfg), v, 0.0).astype(jnp.float32)


def scenarios(key: jax.Array, genomes: jax.Array, cfg: EvalConfig) -> sim.Scenario:
    """Flat (n · trials · 2) scenarios: index ((i · trials) + t) · 2 + direction (0 fwd, 1 bwd)."""
    n = genomes.shape[0]
    k_speed, k_run = jax.random.split(key)
    k_load = jax.random.fold_in(k_speed, 1)  # its own stream: the speed draws stay as they were
    speeds = jax.random.uniform(
        k_speed, (cfg.trials, 2), minval=cfg.min_speed_m_s, maxval=cfg.max_speed_m_s
    )
    speeds = jnp.where(jnp.arange(cfg.trials)[:, None] < cfg.standing_trials, 0.0, speeds)
    heavy = heavy_trials_mask(cfg)[:, None]  # (trials, 1)
    if cfg.heavy_speed_m_s > 0:  # static
        speeds = jnp.where(heavy, cfg.heavy_speed_m_s, speeds)
    fast = fast_trials_mask(cfg)[:, None]  # (trials, 1)
    if cfg.fast_trials:  # static
        speeds = jnp.where(fast, fast_speeds_m_s(cfg)[:, None], speeds)
    target = speeds * jnp.array([1.0, -1.0])  # (trials, 2), signed
    keys = jax.random.split(k_run, (cfg.trials, 2))  # raw or typed keys alike
    rep = lambda a: jnp.broadcast_to(a, (n,) + a.shape).reshape((-1,) + a.shape[2:])  # noqa: E731
    genes = genomes.astype(jnp.float32)
    flat_genes = jnp.repeat(genes, cfg.trials * 2, axis=0)
    m = flat_genes.shape[0]
    full = lambda v: jnp.full((m,), v, jnp.float32)  # noqa: E731
    load_kg = full(0.0)
    if cfg.max_load_pct > 0:  # static: the paper's unloaded evaluation draws nothing
        frac = jax.random.uniform(k_load, (cfg.trials, 1), maxval=cfg.max_load_pct / 100)
        frac = jnp.where(heavy, cfg.heavy_pct() / 100, frac)  # the other trials keep their draws
        frac = jnp.where(fast, 0.0, frac)  # the velocity test (Fig. 4) walks unloaded
        mass_kg = jax.vmap(sim.body_mass_kg)(genes)
        load_kg = (mass_kg[:, None, None] * jnp.broadcast_to(frac, (cfg.trials, 2))).reshape(-1)
    return sim.Scenario(
        genes=flat_genes,
        key=rep(keys),
        target_velocity_m_s=rep(target),
        internal_noise=full(cfg.internal_noise),
        external_noise=full(cfg.external_noise),
        load_kg=load_kg,
        duration_s=rep(jnp.where(heavy, cfg.heavy_seconds or cfg.episode_seconds,
                                 jnp.full((cfg.trials, 2), cfg.episode_seconds, jnp.float32))),
    )  # fmt: skip
