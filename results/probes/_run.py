"""What the probes share: a run folder's latest population, and one batched call of walks."""

import functools
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments"))

import load as L  # noqa: E402

from tangojax import body, checkpoint, evolve, fitness, ga, genome, sim  # noqa: E402


def latest_population(run: Path):
    """(generation, genomes (islands · pop, genes), GAConfig, champion.npz metadata) of `run`."""
    ga_cfg = ga.GAConfig(**json.loads((run / "config.json").read_text())["ga"])
    state = checkpoint.restore_latest(run / evolve.CHECKPOINT_DIR, ga_cfg)
    _, meta = genome.load(str(run / evolve.CHAMPION_FILE))
    pop = np.asarray(state.genomes).reshape(-1, sim.NUM_GENES)
    return int(state.generation), pop, ga_cfg, meta


def selection_setup(run, **eval_overrides):
    """(EvalConfig, key) of `run`'s fixed selection trials: `fitness.select_config` of its
    evaluation and `--select-trials`, and the one key `fitness.make_select_fn` draws.
    `eval_overrides` replace fields of the run's evaluation first (e.g. max_load_pct=170: the
    same keys and load fractions, scaled to another top load)."""
    config = json.loads((Path(run) / "config.json").read_text())
    cfg = fitness.EvalConfig(**(config["eval"] | eval_overrides))
    cfg = fitness.select_config(cfg, config["run"]["select.trials"])
    return cfg, fitness.select_key(config["run"]["select.seed"])


def selection_walks(run, genes, **eval_overrides):
    """`genes` (n, genes) walk `run`'s fixed selection trials (`fitness.select_config` of its
    evaluation and `--select-trials`, with the one key `fitness.make_select_fn` draws), in one
    batched call: (their EvalConfig, that key, scores (n,), host sim.Result (n, trials, 2),
    wall s). `eval_overrides` as `selection_setup` takes them."""
    cfg, key = selection_setup(run, **eval_overrides)
    t0 = time.time()
    score, res = jax.device_get(fitness.make_evaluate(cfg)(key, jnp.asarray(genes, jnp.float32)))
    return cfg, key, score, res, time.time() - t0


def walks(seconds: float, meta: dict, genes, keys, speeds_m_s, loads_kg, **overrides):
    """ONE batched call: walk i is genes[i] (walks, genes) with keys[i], pushed to speeds_m_s[i]
    and loads_kg[i] on the torso, for `seconds`, wired as `meta` (a genome file's metadata)
    records, a non-None override replacing a setting (`genome.walk_settings`, e.g.
    push_point="hip"). A single key or speed is shared by every walk. Returns (host sim.Result,
    wall s)."""
    genes = jnp.asarray(genes, jnp.float32)
    n = genes.shape[0]
    keys = jnp.broadcast_to(jnp.asarray(keys), (n, 2))
    speeds = jnp.broadcast_to(jnp.asarray(speeds_m_s, jnp.float32), (n,))
    cfg = sim.SimConfig(seconds=seconds, **genome.walk_settings(meta, **overrides))
    sc = jax.vmap(sim.scenario)(genes, keys, speeds, jnp.zeros(n), jnp.zeros(n),
                                jnp.asarray(loads_kg, jnp.float32))  # fmt: skip
    t0 = time.time()
    res, _ = jax.device_get(jax.block_until_ready(_rollout(cfg)(sc)))
    return res, time.time() - t0


@functools.cache  # one compile per walk length and wiring: a probe's loop walks them again
def _rollout(cfg: sim.SimConfig):
    return sim.make_batched_rollout(cfg)


def speed_grid(seconds: float, meta: dict, genes, speeds_m_s, keys, **overrides):
    """Every genome (n, genes) pushed to every speed (s,) with every key (t, 2), unloaded, for
    `seconds`, in ONE batched call (`overrides` as `walks` takes them). Returns (fell or
    diverged (n, s, t), host sim.Result of the walks flat in (n, s, t) order, wall s)."""
    genes, keys = np.asarray(genes, np.float32), np.asarray(keys)
    n, s, t = len(genes), len(speeds_m_s), len(keys)
    res, wall = walks(seconds, meta, np.repeat(genes, s * t, axis=0), np.tile(keys, (n * s, 1)),
                      np.tile(np.repeat(np.asarray(speeds_m_s, np.float32), t), n),
                      np.zeros(n * s * t, np.float32), **overrides)  # fmt: skip
    return (np.asarray(res.fell) | np.asarray(res.diverged)).reshape(n, s, t), res, wall


def traced_walk(meta: dict, genes, load_pct: float, seed: int, seconds: float,
                speed_m_s: float = 0.25, **overrides):  # fmt: skip
    """One walk of `genes` traced every step (sim.Trace), pushed to speed_m_s with load_pct % of
    its body mass on the torso and key PRNGKey(seed), wired as `meta` records (`overrides` as
    `walks` takes them). Returns (host Result, host Trace, the torso body's mass kg and its COM
    above the hip m, both with the load)."""
    cfg = sim.SimConfig(seconds=seconds, record_every=1, **genome.walk_settings(meta, **overrides))
    load = float(sim.load_kg(genes, load_pct))
    params = body.from_genes(jnp.asarray(genes[: body.NUM_GENES]))
    mass, com, _ = body._segment_props(params.replace(torso_load_kg=jnp.float32(load)))[0]
    sc = sim.scenario(genes, jax.random.PRNGKey(seed), speed_m_s, load_kg=load)
    res, trace = jax.device_get(_traced(cfg)(sc))
    return res, trace, float(mass), float(com[2])


@functools.cache  # one compile per setting: the probes walk each load with it
def _traced(cfg: sim.SimConfig):
    return jax.jit(lambda sc: sim.rollout(body.base_model(), sc, cfg))


def save_genome(path, genes, meta: dict, **provenance):
    """genome.save of `genes` with `meta`'s scalar entries (a genome file's metadata) and
    `provenance`, which replaces a same-named entry: a blend of a blend, a screen of a screened
    genome."""
    scalars = {k: v for k, v in meta.items() if np.ndim(v) == 0}
    genome.save(str(path), genes, **(scalars | provenance))


def screen_key(seed: int = 9) -> jax.Array:
    """The one key of every course walk of the screens: split(PRNGKey(seed))[0], apart from
    load.py's seed 0, so that its test stays unseen."""
    return jax.random.split(jax.random.PRNGKey(seed), 1)[0]


def load_course(meta: dict, genes, loads_pct, key, distance_m=60.0, speed_m_s=0.25):
    """Fig. 6's course as load.py walks it (pushed to speed_m_s long enough for distance_m),
    every genome (n, genes) at every load (k,) in % of its own body mass, in ONE batched call.
    Returns (signed distance m (n, k), torque per metre (n, k), covered (n, k), host
    sim.Result of the n · k walks, wall s)."""
    genes = np.asarray(genes, np.float32)
    body_kg = np.array([L.C.body_mass_kg(g) for g in genes])
    load_kg = np.asarray(loads_pct, np.float32)[None, :] / 100.0 * body_kg[:, None]
    k = load_kg.shape[1]
    res, wall = walks(distance_m / speed_m_s, meta, np.repeat(genes, k, axis=0), key, speed_m_s,
                      load_kg.ravel().astype(np.float32))  # fmt: skip
    dist, per_m, covered = course(res, (len(genes), k), distance_m)
    return dist, per_m, covered, res, wall


def per_metre(total, dist):
    """`total` (a Result field) per metre of `dist`, reshaped like it (NaN under load.py's
    MIN_DISTANCE_M)."""
    tot = np.asarray(total).reshape(dist.shape)
    return np.where(np.abs(dist) > L.MIN_DISTANCE_M, tot / np.maximum(np.abs(dist), 1e-9), np.nan)


def course(res, shape, distance_m: float):
    """Fig. 6 course figures of `walks` results reshaped to `shape`: (signed distance m, torque
    per metre N·m·s/m (NaN under load.py's MIN_DISTANCE_M), covered: neither fell nor diverged
    and within load.py's REACHED_TOLERANCE of `distance_m`)."""
    dist = np.asarray(res.distance_m).reshape(shape)
    per_m = per_metre(res.torque_integral_nms, dist)
    bad = (np.asarray(res.fell) | np.asarray(res.diverged)).reshape(shape)
    covered = ~bad & (np.abs(dist - distance_m) <= L.REACHED_TOLERANCE * distance_m)
    return dist, per_m, covered
