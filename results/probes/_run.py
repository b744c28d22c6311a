"""What the probes share: a run folder's latest population, and one batched call of walks."""

import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from tangojax import checkpoint, evolve, ga, genome, sim


def latest_population(run: Path):
    """(generation, genomes (islands · pop, genes), GAConfig, champion.npz metadata) of `run`."""
    ga_cfg = ga.GAConfig(**json.loads((run / "config.json").read_text())["ga"])
    state = checkpoint.restore_latest(run / evolve.CHECKPOINT_DIR, ga_cfg)
    _, meta = genome.load(str(run / evolve.CHAMPION_FILE))
    pop = np.asarray(state.genomes).reshape(-1, sim.NUM_GENES)
    return int(state.generation), pop, ga_cfg, meta


def walks(seconds: float, meta: dict, genes, keys, speeds_m_s, loads_kg):
    """ONE batched call: walk i is genes[i] (walks, genes) with keys[i], pushed to speeds_m_s[i]
    and loads_kg[i] on the torso, for `seconds`, wired as `meta` (a genome file's metadata)
    records. A single key or speed is shared by every walk. Returns (host sim.Result, wall s)."""
    genes = jnp.asarray(genes, jnp.float32)
    n = genes.shape[0]
    keys = jnp.broadcast_to(jnp.asarray(keys), (n, 2))
    speeds = jnp.broadcast_to(jnp.asarray(speeds_m_s, jnp.float32), (n,))
    cfg = sim.SimConfig(seconds=seconds, **genome.walk_settings(meta))
    sc = jax.vmap(sim.scenario)(genes, keys, speeds, jnp.zeros(n), jnp.zeros(n),
                                jnp.asarray(loads_kg, jnp.float32))  # fmt: skip
    t0 = time.time()
    res, _ = jax.device_get(jax.block_until_ready(sim.make_batched_rollout(cfg)(sc)))
    return res, time.time() - t0
