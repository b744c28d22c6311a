"""Orbax checkpoints of the GA state, with the config as JSON metadata.

The state is stored as a flat dict of its leaves (``leaf_0000`` ...): that works for any
strategy's state (evosax/optax internals included) and the PRNG key is a raw uint32 array.
Restoring rebuilds the pytree from a fresh `ga.init` template, so the restored state has
exactly the structure, dtypes and (non-)weak types of a live one: resume = no recompile and a
bit-identical continuation.

Several processes (`jax.distributed`): every process calls `save` and `restore_latest` with the
same state (orbax coordinates them; process 0 writes the replicated arrays and the metadata),
and the checkpoint folder must be on a file system that every process sees.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from tangojax import ga, shard

MAX_TO_KEEP = 3


class CheckpointError(ValueError):
    """Refused restore. `field` names the differing setting when that is the reason."""

    def __init__(self, message: str, field: str | None = None):
        super().__init__(message)
        self.field = field


def config_dict(cfg: ga.GAConfig) -> dict:
    # as JSON stores it, so that a tuple field (gene_floor) compares equal after a round trip
    return json.loads(json.dumps(dataclasses.asdict(cfg)))


def _manager(directory: Path, create: bool):
    import orbax.checkpoint as ocp

    options = ocp.CheckpointManagerOptions(
        max_to_keep=MAX_TO_KEEP, create=create, enable_async_checkpointing=False
    )
    return ocp.CheckpointManager(directory.absolute(), options=options)


def _leaves(state: ga.GAState) -> dict:
    return {f"leaf_{i:04d}": x for i, x in enumerate(jax.tree.leaves(state))}


def _layout(state: ga.GAState) -> list:
    return [[list(np.shape(x)), str(x.dtype)] for x in jax.tree.leaves(state)]


def latest_generation(directory) -> int | None:
    """Generation of the newest checkpoint in `directory`, None if there is none."""
    directory = Path(directory)
    if not directory.is_dir():
        return None
    with _manager(directory, create=False) as mngr:
        return mngr.latest_step()


def save(directory, state: ga.GAState, cfg: ga.GAConfig, *, meta: dict | None = None) -> int:
    """Save `state` as step = its generation (keeps the last MAX_TO_KEEP). Returns the step."""
    import orbax.checkpoint as ocp

    step = int(state.generation)
    info = {
        "config": config_dict(cfg),
        "num_genes": int(state.genomes.shape[-1]),
        "generation": step,
        "layout": _layout(state),
        "run": dict(meta or {}),
    }
    with _manager(Path(directory), create=True) as mngr:
        if step in mngr.all_steps():
            return step
        args = ocp.args.Composite(
            state=ocp.args.StandardSave(_leaves(state)), meta=ocp.args.JsonSave(info)
        )
        mngr.save(step, args=args)
        mngr.wait_until_finished()
    return step


def _read_info(mngr, step) -> dict:
    import orbax.checkpoint as ocp

    return mngr.restore(step, args=ocp.args.Composite(meta=ocp.args.JsonRestore())).meta


def read_metadata(directory) -> dict:
    """The latest checkpoint's run metadata (the `meta` given to `save`)."""
    directory = Path(directory)
    step = latest_generation(directory)
    if step is None:
        raise CheckpointError(f"no checkpoint found in {directory}")
    with _manager(directory, create=False) as mngr:
        return _read_info(mngr, step)["run"]


def _saved_config(info: dict) -> dict:
    """The GAConfig a checkpoint was written under, as JSON. A field added after it was
    written reads as its default there: the run had that behaviour (e.g. mutation_gene_prob
    = 1, every gene mutated)."""
    return {**config_dict(ga.GAConfig()), **info["config"]}


def _first_difference(saved: dict, now: dict) -> str | None:
    for key in list(now) + [k for k in saved if k not in now]:
        if saved.get(key) != now.get(key):
            return key
    return None


def check_compatible(
    directory,
    cfg: ga.GAConfig,
    *,
    expect: dict | None = None,
    num_genes: int | None = None,
    defaults: dict | None = None,
) -> dict:
    """Refuse (CheckpointError) unless `directory` has a checkpoint matching cfg / expect.

    defaults: for keys of `expect` added after older checkpoints were written, the value those
    runs had; a checkpoint that lacks such a key is read as holding it.
    The message (and `.field`) names the first differing field. Returns the saved info.
    Reads metadata only; creates nothing.
    """
    directory = Path(directory)
    step = latest_generation(directory)
    if step is None:
        raise CheckpointError(f"no checkpoint found in {directory}")
    with _manager(directory, create=False) as mngr:
        info = _read_info(mngr, step)
    now = config_dict(cfg)
    saved_cfg = _saved_config(info)
    field = _first_difference(saved_cfg, now)
    if field is not None:
        raise CheckpointError(
            f"config field '{field}' differs from the checkpoint "
            f"(checkpoint: {saved_cfg.get(field)!r}, now: {now.get(field)!r})",
            field,
        )
    for key, value in (expect or {}).items():
        # JSON round trip so tuples/lists and ints/floats compare as they were stored.
        saved = info["run"].get(key, (defaults or {}).get(key))
        if json.loads(json.dumps(value)) != saved:
            raise CheckpointError(
                f"'{key}' differs from the checkpoint (checkpoint: {saved!r}, now: {value!r})",
                key,
            )
    genes = info["num_genes"]
    if num_genes is not None and num_genes != genes:
        raise CheckpointError(
            f"'num_genes' differs from the checkpoint (checkpoint: {genes}, now: {num_genes})",
            "num_genes",
        )
    return {**info, "step": step}


def restore_latest(
    directory,
    cfg: ga.GAConfig,
    *,
    expect: dict | None = None,
    num_genes: int | None = None,
    mesh=None,
    defaults: dict | None = None,
) -> ga.GAState:
    """Restore the newest checkpoint in `directory` (after `check_compatible`).

    Raises CheckpointError when there is none, when `cfg` differs from the saved config, or
    when a key of `expect` differs from the saved run metadata (`defaults` as in
    `check_compatible`). With a `mesh` the arrays are
    read onto all of its devices (every process gets its copy); the checkpoint may have been
    written on any number of devices. The result is uncommitted either way.
    """
    import orbax.checkpoint as ocp

    info = check_compatible(directory, cfg, expect=expect, num_genes=num_genes, defaults=defaults)
    template = ga.init(jax.random.PRNGKey(0), cfg, info["num_genes"])
    if _layout(template) != info["layout"]:
        raise CheckpointError(f"checkpoint in {directory} has an incompatible state layout")
    target = template
    if shard.spans_devices(mesh):  # orbax restores onto the target's sharding
        target = shard.put_replicated(template, mesh)
    with _manager(Path(directory), create=False) as mngr:
        args = ocp.args.Composite(state=ocp.args.StandardRestore(_leaves(target)))
        restored = mngr.restore(info["step"], args=args).state
    # Via host numpy: orbax returns *committed* arrays, and committed inputs give a different
    # compilation (cache) key than a fresh run's; uncommitted ones reuse the same executable.
    leaves = [jnp.asarray(np.asarray(restored[f"leaf_{i:04d}"])) for i in range(len(restored))]
    return jax.tree.unflatten(jax.tree.structure(template), leaves)


def restore_population(directory) -> tuple[int, np.ndarray]:
    """(generation, genomes (islands, pop, genes)) of the newest checkpoint in `directory`,
    under the config saved with it: to seed a new run with an earlier run's population, e.g.
    the next step of a staircase of heavier loads. Raises CheckpointError when there is none."""
    directory = Path(directory)
    step = latest_generation(directory)
    if step is None:
        raise CheckpointError(f"no checkpoint found in {directory}")
    with _manager(directory, create=False) as mngr:
        cfg = ga.GAConfig(**_saved_config(_read_info(mngr, step)))
    state = restore_latest(directory, cfg)
    return int(state.generation), np.asarray(state.genomes)
