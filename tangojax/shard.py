"""Spread the flat evaluation batch over devices: every GPU of a host, and many hosts.

One 1-D mesh (axis `AXIS`) holds the devices. Only the (individual × trial × direction) walks
are split over it: `map_batch` pads the flat batch to a multiple of the mesh size (repeating a
valid walk), runs `vmap(fn)` (or a `local_map`, e.g. the CPU's sub-batches of
`tangojax.sim.map_walks`) on each device's slice under `shard_map` (no communication inside:
every walk is independent), gathers the results and drops the padding. Everything else (the GA
state, breeding, the per-individual reduction) stays replicated, so a generation is still one
compiled step and the only traffic is that gather.

Exactness: no reduction crosses walks before the gather, so how the devices are laid out adds no
rounding (2 processes x 2 devices give bit for bit what 1 x 4 give). Against one device, each
device runs the rollout on a smaller batch, and XLA:CPU rounds a walk slightly differently for
different batch shapes (as it does on one device for a vmap of 2 walks vs 6): fitness then
agrees to ~1e-5 relative after a short episode and the genomes bred from it are identical
(tests/test_shard.py); chaotic walks can amplify that over long episodes.

Multi-host: `initialize_distributed` (before anything touches a device), then `make_mesh` spans
the devices of every process; `is_writer` picks the one process that writes files.
"""

from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

AXIS = "walks"
# Environment variables that announce the size of a multi-process launch (srun, mpirun), so
# `jax.distributed.initialize()` can auto-detect the rest. SLURM_STEP_NUM_TASKS, not
# SLURM_NTASKS: the latter is also set in a plain `salloc` shell, where no peers will come.
_CLUSTER_SIZE_VARS = ("SLURM_STEP_NUM_TASKS", "OMPI_COMM_WORLD_SIZE")


def cluster_processes() -> int:
    """Number of processes the launcher's environment announces (1 when none does)."""
    for var in _CLUSTER_SIZE_VARS:
        try:
            return max(int(os.environ[var]), 1)
        except (KeyError, ValueError):
            continue
    return 1


def initialize_distributed(
    coordinator: str | None = None, num_processes: int | None = None, process_id: int | None = None
) -> bool:
    """`jax.distributed.initialize` from explicit values or the cluster; True if it was called.

    Any value given -> initialize with them (JAX fills the missing ones from a SLURM / Open MPI
    environment, or raises). None given -> initialize with auto-detection when the environment
    announces a launch of several processes, and call nothing otherwise (a single host).
    Must run before the first JAX computation.
    """
    if coordinator is None and num_processes is None and process_id is None:
        if cluster_processes() <= 1:
            return False
        jax.distributed.initialize()
        return True
    jax.distributed.initialize(
        coordinator_address=coordinator, num_processes=num_processes, process_id=process_id
    )
    return True


def is_writer() -> bool:
    """True on the one process that writes files (metrics, champion, config): process 0."""
    return jax.process_index() == 0


def set_cpu_devices(n: int) -> None:
    """Ask JAX for `n` CPU devices (`jax_num_cpu_devices`), so that a CPU's walks can be split
    over its cores like over GPUs. ValueError if JAX has already started with another count."""
    try:
        jax.config.update("jax_num_cpu_devices", int(n))
    except RuntimeError:  # the backends are up (a caller in this process ran JAX)
        have = len(jax.devices("cpu"))
        if have != n:
            raise ValueError(f"JAX has already started in this process with {have} CPU "
                             "device(s); ask before anything runs JAX") from None  # fmt: skip


def make_mesh(n_devices: int | None = None) -> Mesh:
    """1-D mesh over the first `n_devices` local devices of EVERY process (default: all).

    Devices are ordered by process, then local id. ValueError if a process has fewer.
    """
    local = jax.local_device_count()
    n = local if n_devices is None else int(n_devices)
    if not 1 <= n <= local:
        raise ValueError(f"asked for {n} devices per process, but only {local} are available")
    devices = []
    for p in range(jax.process_count()):
        mine = sorted((d for d in jax.devices() if d.process_index == p), key=lambda d: d.id)
        devices += mine[:n]
    return Mesh(np.array(devices), (AXIS,))


def spans_devices(mesh: Mesh | None) -> bool:
    """True for a mesh of several devices (a 1-device mesh or None: the plain path)."""
    return mesh is not None and mesh.size > 1


def describe(mesh: Mesh | None) -> str:
    """One line for logs: how many devices of which kind over how many processes."""
    if mesh is None:
        d = jax.devices()[0]
        return f"1 {d.platform} device ({d.device_kind}), no sharding"
    d = mesh.devices.flat[0]
    procs = len({x.process_index for x in mesh.devices.flat})
    return (
        f"{mesh.size} {d.platform} device(s) ({d.device_kind}) over {procs} process(es), "
        f"1-D axis {AXIS!r}"
    )


def padded_size(n: int, k: int) -> int:
    """n rounded up to a multiple of k."""
    return -(-n // k) * k


def pad_to_multiple(tree, k: int):
    """-> (tree, n_valid): axis 0 of every leaf padded to a multiple of k by repeating row 0.

    Row 0 is a valid item, so padded slots run a real (wasted) computation, never NaNs;
    drop them with `x[:n_valid]`. Works on typed PRNG key arrays and inside jit.
    """
    leaves = jax.tree.leaves(tree)
    if not leaves:
        return tree, 0
    n = leaves[0].shape[0]
    if any(x.shape[0] != n for x in leaves):
        raise ValueError("all leaves must share the leading (batch) axis")
    extra = padded_size(n, k) - n
    if extra == 0:
        return tree, n
    pad = lambda x: jnp.concatenate([x, jnp.repeat(x[:1], extra, axis=0)])  # noqa: E731
    return jax.tree.map(pad, tree), n


def shard_batch(tree, mesh: Mesh):
    """Constrain axis 0 of every leaf to be split over the mesh (its size must divide it)."""
    return jax.lax.with_sharding_constraint(tree, NamedSharding(mesh, P(AXIS)))


def replicated(mesh: Mesh) -> NamedSharding:
    """The sharding of an array held whole by every device of the mesh."""
    return NamedSharding(mesh, P())


def replicate(tree, mesh: Mesh):
    """Constrain every leaf to be whole on every device of the mesh (inside jit: a gather)."""
    return jax.lax.with_sharding_constraint(tree, replicated(mesh))


def put_replicated(tree, mesh: Mesh):
    """Host values -> arrays replicated over the mesh, also across processes.

    Every process must pass the same values (true for a seeded GA state or a model built from
    the same file). Only jax.Array leaves move; numpy leaves stay trace-time constants.
    """
    sharding = replicated(mesh)

    def put(x):
        if not isinstance(x, jax.Array):
            return x
        if x.sharding == sharding:
            return x
        host = np.asarray(x)
        return jax.make_array_from_callback(host.shape, sharding, lambda idx: host[idx])

    return jax.tree.map(put, tree)


def map_batch(fn, batch, mesh: Mesh, *args, local_map=None):
    """`vmap(fn, (0, None, ...))(batch, *args)` with the batch (axis 0) split over the mesh.

    Pads to a multiple of the mesh size, runs each device's slice under `shard_map`, gathers
    and drops the padding; the result is replicated. Call inside jit. Arrays `fn` needs whole
    go in `args` (replicated), not in a closure: inside `shard_map` a closed-over array keeps
    its mesh sharding, which indexing then trips over. `local_map(fn, slice, *args)` maps `fn`
    over one device's slice instead of vmap (`tangojax.sim.map_walks`: sub-batches on a CPU).
    """
    padded, n = pad_to_multiple(batch, mesh.size)
    if local_map is None:
        vfn = jax.vmap(fn, in_axes=(0,) + (None,) * len(args))
    else:

        def vfn(b, *a):
            return local_map(fn, b, *a)

    specs = (P(AXIS),) + (P(),) * len(args)
    # check_vma off: MJX's lax.cond branches mix per-device and replicated values, which the
    # checker refuses; nothing inside communicates, so there is nothing for it to protect.
    run = jax.shard_map(vfn, mesh=mesh, in_specs=specs, out_specs=P(AXIS), check_vma=False)
    out = run(shard_batch(padded, mesh), *args)
    return replicate(jax.tree.map(lambda x: x[:n], out), mesh)


def barrier(name: str) -> None:
    """Wait until every process gets here (no-op on one process)."""
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        multihost_utils.sync_global_devices(name)


def any_process(flag: bool) -> bool:
    """True if `flag` is true on any process (so all stop together); every process must call."""
    if jax.process_count() == 1:
        return bool(flag)
    from jax.experimental import multihost_utils

    return bool(np.any(multihost_utils.process_allgather(np.asarray(flag, np.int32))))
