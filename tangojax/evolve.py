"""Run the GA for many generations: compiled chunks of K generations, a thin Python driver.

`make_run_chunk` compiles K generations into one `lax.scan`, so the host syncs only once per
chunk. `run` loops over chunks and does the I/O: metrics.jsonl, checkpoints, champion.npz,
a progress bar, and a clean stop on SIGTERM / Ctrl-C (finish the chunk, save, return).

With a `mesh` (`tangojax.shard`) the state is replicated on every device of every process; all
processes run the same loop and save checkpoints together (orbax needs every process), but only
process 0 writes metrics.jsonl and champion.npz and prints.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import signal
import time
from collections.abc import Callable
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from tangojax import checkpoint, ga, shard

METRICS_FILE = "metrics.jsonl"
CHAMPION_FILE = "champion.npz"
CHECKPOINT_DIR = "checkpoints"


def make_run_chunk(cfg: ga.GAConfig, fitness_fn: ga.FitnessFn, k: int, mesh=None, select_fn=None):
    """-> run_chunk(state, n=k) -> (state, Metrics stacked on a leading (k,) axis).

    Runs n <= k generations (n is dynamic: one compilation serves short first/last chunks);
    rows n..k-1 of the metrics are `Metrics.empty()` (generation -1). Bit-identical to n calls
    of `ga.make_step` (select_fn: see there). Same (cfg, fitness_fn object, k, mesh,
    select_fn) -> the same compiled function.
    With a mesh of several devices, pass a state from `shard.put_replicated`; the outputs are
    replicated too.
    """
    try:
        hash((fitness_fn, select_fn))
    except TypeError:
        return _make_run_chunk(cfg, fitness_fn, k, mesh, select_fn)
    return _cached_run_chunk(cfg, fitness_fn, k, mesh, select_fn)


def _make_run_chunk(cfg: ga.GAConfig, fitness_fn: ga.FitnessFn, k: int, mesh=None, select_fn=None):
    if k < 1:
        raise ValueError(f"chunk length must be >= 1, got {k}")
    step = ga.make_step(cfg, fitness_fn, jit=False, select_fn=select_fn)

    def skip(state):
        return state, ga.Metrics.empty()

    def chunk(state, n):
        def body(s, i):
            # cond, not where: skipped iterations cost nothing (no fitness evaluation).
            return lax.cond(i < n, step, skip, s)

        return lax.scan(body, state, jnp.arange(k, dtype=jnp.int32))

    sharded = shard.spans_devices(mesh)
    # Pinned replicated outputs: a state every process holds whole (host reads, orbax saves).
    compiled = jax.jit(chunk, out_shardings=shard.replicated(mesh) if sharded else None)

    def run_chunk(state, n: int | None = None):
        n = k if n is None else int(n)
        if not 1 <= n <= k:
            raise ValueError(f"n must be in [1, {k}], got {n}")
        n = jnp.asarray(n, jnp.int32)
        return compiled(state, shard.put_replicated(n, mesh) if sharded else n)

    run_chunk.jitted = compiled  # exposed for compile-count checks
    return run_chunk


_cached_run_chunk = functools.lru_cache(maxsize=8)(_make_run_chunk)


def metrics_rows(metrics: ga.Metrics, n: int) -> list[dict]:
    """First n rows of stacked metrics as JSON-ready dicts (non-finite -> None)."""
    host = jax.device_get(metrics)
    cols = {f.name: np.asarray(getattr(host, f.name))[:n] for f in dataclasses.fields(host)}
    rows = []
    for i in range(n):
        row = {}
        for name, col in cols.items():
            v = col[i].item()
            row[name] = v if not isinstance(v, float) or math.isfinite(v) else None
        rows.append(row)
    return rows


def save_champion(path: Path, state: ga.GAState, meta: dict) -> None:
    """Atomically write the best-so-far genome + metadata (npz entries) to `path`."""
    entries = {
        "genes": np.asarray(state.best_genome, np.float32),
        "fitness": np.asarray(state.best_fitness, np.float32),
        "generation": np.asarray(state.best_generation, np.int32),
    }
    for k, v in meta.items():
        if v is not None:
            a = np.asarray(v)
            # Object arrays would need allow_pickle to load: store those as JSON text.
            entries[k] = np.asarray(json.dumps(v)) if a.dtype == object else a
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez(tmp, **entries)
    os.replace(tmp, path)


def _truncate_metrics(path: Path, generation: int) -> None:
    """Drop metric lines the resumed run will regenerate (generation >= `generation`)."""
    if not path.exists():
        return
    keep = []
    for ln in path.read_text().splitlines():
        try:
            if json.loads(ln)["generation"] < generation:
                keep.append(ln + "\n")
        except (ValueError, KeyError, TypeError):  # a line cut short by a crash
            pass
    path.write_text("".join(keep))


class _StopFlag:
    """SIGTERM / first Ctrl-C request a clean stop after the chunk; a second Ctrl-C aborts."""

    def __init__(self):
        self.stop = False
        self._old = {}

    def _handle(self, signum, frame):
        if self.stop and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.stop = True

    def __enter__(self):
        for sig in (signal.SIGTERM, signal.SIGINT):
            try:
                self._old[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread: no handlers, no clean stop
                pass
        return self

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)


@dataclasses.dataclass
class RunResult:
    state: ga.GAState
    stopped: bool  # True when a signal cut the run short (state is checkpointed)


def run(
    cfg: ga.GAConfig,
    fitness_fn: ga.FitnessFn,
    num_genes: int,
    *,
    out_dir: str | os.PathLike,
    generations: int,
    seed: int = 0,
    chunk: int = 10,
    checkpoint_every: int = 50,
    resume: bool = False,
    run_meta: dict | None = None,
    champion_meta: dict | None = None,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
    seed_genome=None,
    mesh=None,
    run_meta_defaults: dict | None = None,
    select_fn=None,
) -> RunResult:
    """Evolve to `generations` total, writing metrics.jsonl, checkpoints/, champion.npz.

    run_meta: JSON-able run settings that must not change on resume (seed, problem, ...);
    stored with each checkpoint and checked by `checkpoint.restore_latest`.
    run_meta_defaults: values of run_meta keys that older checkpoints lack (`check_compatible`).
    champion_meta: extra npz entries for champion.npz (e.g. the eval config walk.py needs).
    mesh: the devices `fitness_fn` shards over (`shard.make_mesh`); the device count may differ
    between a run and its resume.
    select_fn: the `champion.SelectFn` that `ga.make_step` needs when cfg.select_top > 0.
    """
    out = Path(out_dir)
    ckpt_dir = out / CHECKPOINT_DIR
    metrics_path = out / METRICS_FILE
    run_meta = dict(run_meta or {})
    champion_meta = {"seed": seed, "strategy": cfg.strategy, **(champion_meta or {})}
    writer = shard.is_writer()
    say = (log or (lambda s: print(s, flush=True))) if writer else (lambda s: None)

    wall0 = 0.0
    if resume:
        state = checkpoint.restore_latest(
            ckpt_dir, cfg, expect=run_meta, num_genes=num_genes, mesh=mesh,
            defaults=run_meta_defaults,
        )  # fmt: skip
        wall0 = float(checkpoint.read_metadata(ckpt_dir).get("wall_s", 0.0))
        if writer:
            _truncate_metrics(metrics_path, int(state.generation))
        say(f"resumed from generation {int(state.generation)} in {ckpt_dir}")
    else:
        if checkpoint.latest_generation(ckpt_dir) is not None:
            raise ValueError(f"{ckpt_dir} already holds checkpoints; resume or use a new out_dir")
        state = ga.init(jax.random.PRNGKey(seed), cfg, num_genes, seed_genome)
        if writer:
            _truncate_metrics(metrics_path, 0)
    out.mkdir(parents=True, exist_ok=True)
    if shard.spans_devices(mesh):
        state = shard.put_replicated(state, mesh)

    run_chunk = make_run_chunk(cfg, fitness_fn, chunk, mesh, select_fn)
    start_gen = gen = int(state.generation)
    t0 = time.perf_counter() - wall0
    last_saved = gen if resume else -1
    last_print = 0.0
    timed = []  # (generations, seconds) of chunks after the first (which includes compiling)

    def save():
        nonlocal last_saved
        if last_saved == gen:
            return
        meta = {**run_meta, "wall_s": time.perf_counter() - t0}
        checkpoint.save(ckpt_dir, state, cfg, meta=meta)  # every process: orbax needs all
        if writer:
            save_champion(out / CHAMPION_FILE, state, champion_meta)
        last_saved = gen

    bar = _Progress(progress and writer, generations, gen)
    mfile = metrics_path.open("a") if writer else open(os.devnull, "w")
    stop = False
    with _StopFlag() as flag, bar, mfile:
        while gen < generations and not stop:
            # Two 1-generation chunks first: fast feedback, then a compile-free timing.
            k = 1 if gen - start_gen < 2 else chunk
            next_ckpt = (gen // checkpoint_every + 1) * checkpoint_every
            n = min(k, generations - gen, next_ckpt - gen)
            tc = time.perf_counter()
            state, metrics = run_chunk(state, n)
            rows = metrics_rows(metrics, n)  # host sync
            now = time.perf_counter()
            if gen > start_gen:
                timed.append((n, now - tc))
            for i, row in enumerate(rows):
                row["wall_s"] = round(tc - t0 + (now - tc) * (i + 1) / n, 4)
                mfile.write(json.dumps(row) + "\n")
            mfile.flush()
            gen += n
            rate = sum(g for g, _ in timed) / max(sum(s for _, s in timed), 1e-9)
            best = float(state.best_fitness)
            eta = (generations - gen) / rate if timed else float("nan")
            bar.update(gen, best, rate if timed else float("nan"), _hms(eta))
            # Log lines: the first two generations, the end, and every 10 s without a bar.
            periodic = not bar.active and now - last_print > 10
            if gen - start_gen <= 2 or periodic or gen >= generations:
                last_print = now
                first = " (incl. compile)" if gen - start_gen == 1 else ""
                say(
                    f"gen {gen}/{generations} best {_num(best if math.isfinite(best) else None)} "
                    f"mean {_num(rows[-1]['mean_fitness'])} "
                    f"{(now - tc) / n:.3f} s/gen{first}" + (f", ETA {_hms(eta)}" if timed else "")
                )
            if gen % checkpoint_every == 0:
                save()
            stop = shard.any_process(flag.stop)  # a signal on one host stops them all
        save()
    if stop:
        say(f"stopped at generation {gen}; checkpoint saved in {ckpt_dir} (resume with --resume)")
    return RunResult(state=state, stopped=stop)


def _num(v) -> str:
    return "n/a" if v is None else f"{v:.6g}"


def _hms(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = int(seconds)
    return f"{s // 3600:d}:{s // 60 % 60:02d}:{s % 60:02d}"


class _Progress:
    """rich progress bar on an interactive terminal; a no-op otherwise (log lines suffice)."""

    def __init__(self, enabled: bool, total: int, done: int):
        self.bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn

        console = Console(stderr=True)
        if not console.is_terminal:
            return
        self.bar = Progress(
            TextColumn("gen {task.completed}/{task.total}"),
            BarColumn(),
            TextColumn("best {task.fields[best]:.5g}"),
            TextColumn("{task.fields[rate]:.2f} gen/s"),
            TextColumn("ETA {task.fields[eta]}"),
            console=console,
        )
        self.task = self.bar.add_task(
            "evolve", total=total, completed=done, best=-math.inf, rate=math.nan, eta="?"
        )

    @property
    def active(self) -> bool:
        return self.bar is not None

    def __enter__(self):
        if self.bar is not None:
            self.bar.start()
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.stop()

    def update(self, gen: int, best: float, rate: float, eta: str):
        if self.bar is not None:
            self.bar.update(self.task, completed=gen, best=best, rate=rate, eta=eta)
