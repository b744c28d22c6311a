"""Shared plumbing of the §5 figure scripts: flags, one batched rollout, traces, stick figures, I/O.

Every script flattens all of its conditions × trials into ONE axis of `sim.Scenario` and makes ONE
call of `run_batch`. The batch is padded to a bucket size (`bucket`), and the jitted function is
cached per `SimConfig` (`runner`), so scripts run in one process (the tests) share a single
compilation as long as they use the same `--seconds`. Every script records traces (qpos, foot
forces, …) every `RECORD_EVERY` physics steps, again so that they all use the same compiled code.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math
import os
import shlex
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.progress import track as _track  # noqa: E402

try:
    import tangojax  # noqa: F401
except ImportError:  # running from a checkout without `pip install -e .`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tangojax import body, genome, sim  # noqa: E402
from tangojax.cli import Parser, fail, nonneg_int, positive_float, positive_int  # noqa: E402

RECORD_EVERY = 4  # trace sample every 4 physics steps = 20 ms
TRACE_DT_S = RECORD_EVERY * body.TIMESTEP_S
MIN_BATCH = 32  # batches are padded to max(MIN_BATCH, next power of two): few distinct shapes
CONTACT_FRACTION = sim.TOUCHDOWN_FRACTION  # foot force > 10 % of body weight = contact
LEFT_COLOR, RIGHT_COLOR, TORSO_COLOR = "tab:blue", "tab:orange", "0.15"
console = Console(stderr=True)


# --- command line -------------------------------------------------------------------------------


def parser(prog: str, doc: str, *, trials: int, seconds: float | str, genome_required=True):
    """Parser with the flags every script shares: --genome --seed --out --trials --seconds.

    `seconds` is the default, or a text saying how the script derives it (then the default is None).
    """
    p = Parser(prog=prog, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--genome",
        required=genome_required,
        default=None,
        help="genome .npz (a 'genes' array, e.g. champion.npz) or 'handset'",
    )
    p.add_argument("--seed", type=nonneg_int, default=0, help="PRNG seed (default 0)")
    p.add_argument("--out", default="results", help="output folder (default results)")
    p.add_argument(
        "--trials",
        type=positive_int,
        default=trials,
        help=f"walks per condition, each with its own key (default {trials})",
    )
    dflt = seconds if isinstance(seconds, str) else f"{seconds:g}"
    p.add_argument("--seconds", type=positive_float,
                   default=None if isinstance(seconds, str) else seconds,
                   help=f"simulated seconds per walk, a multiple of {TRACE_DT_S:g} s "
                        f"(default {dflt})")  # fmt: skip
    return p


def float_list(text: str) -> tuple[float, ...]:
    """argparse type: comma-separated finite numbers, e.g. '-0.2,0.1,0.3'."""
    try:
        vals = tuple(float(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a comma-separated list of numbers"
        ) from None
    if not vals or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"{text!r} must hold at least one finite number")
    return vals


def load_genome(prog: str, spec: str) -> tuple[np.ndarray, dict]:
    """`genome.load`, refusing a bad --genome in one line (exit 2)."""
    try:
        return genome.load(spec)
    except ValueError as exc:
        fail(prog, f"argument --genome: {exc}")


def check_out(prog: str, out: str) -> Path:
    """Refuse an --out that cannot become a folder; creates nothing."""
    p = Path(out)
    if p.exists() and not p.is_dir():
        fail(prog, f"argument --out: {out} exists and is not a folder")
    here = next(a for a in [p.absolute(), *p.absolute().parents] if a.exists())
    if not (here.is_dir() and os.access(here, os.W_OK)):
        fail(prog, f"argument --out: cannot write into {out} ({here} is not a writable folder)")
    return p


def trace_seconds(prog: str, seconds: float) -> float:
    """--seconds rounded to whole trace intervals (refused if shorter than one)."""
    n = round(seconds / TRACE_DT_S)
    if n < 1:
        fail(prog, f"argument --seconds: {seconds:g} is shorter than one trace interval "
                   f"({TRACE_DT_S:g} s)")  # fmt: skip
    return n * TRACE_DT_S


def command(prog: str, argv) -> str:
    """The shell command that reproduces this run."""
    return " ".join(["python", f"experiments/{prog}"] + [shlex.quote(a) for a in argv])


# --- one batched rollout ------------------------------------------------------------------------


def sim_config(seconds: float, meta: dict | None = None, **overrides) -> sim.SimConfig:
    """The SimConfig of every script: traces on, noise terms compiled in (e = 0 is a plain walk),
    and the walk settings recorded in the genome's metadata `meta` (controller wiring, hop limit,
    push point), each replaced by a non-None override (`genome.walk_settings`)."""
    n = max(1, round(seconds / TRACE_DT_S))
    return sim.SimConfig(seconds=n * TRACE_DT_S, record_every=RECORD_EVERY, noise=True,
                         **genome.walk_settings(meta or {}, **overrides))  # fmt: skip


def trial_keys(seed: int, trials: int) -> jax.Array:
    """(trials, 2) keys; trial t uses the same key in every condition (common random numbers)."""
    return jax.random.split(jax.random.PRNGKey(seed), trials)


def scenarios(genes, keys, target_velocity_m_s, internal_noise=0.0, external_noise=0.0,
              load_kg=0.0, duration_s=np.inf) -> sim.Scenario:  # fmt: skip
    """Flat batch of scenarios: every argument but `genes` is broadcast to one leading axis."""
    keys = jnp.asarray(keys)
    cols = [target_velocity_m_s, internal_noise, external_noise, load_kg, duration_s]
    n = max([keys.shape[0]] + [np.size(c) for c in cols])
    cols = [np.broadcast_to(np.asarray(c, np.float32), (n,)) for c in cols]
    keys = jnp.broadcast_to(keys, (n,) + keys.shape[1:])
    return jax.vmap(sim.scenario, in_axes=(None, 0, 0, 0, 0, 0, 0))(
        jnp.asarray(genes, jnp.float32), keys, *map(jnp.asarray, cols)
    )


def bucket(n: int) -> int:
    """Padded batch size: max(MIN_BATCH, next power of two ≥ n)."""
    return max(MIN_BATCH, 1 << max(0, int(n) - 1).bit_length())


@functools.lru_cache(maxsize=4)
def runner(cfg: sim.SimConfig):
    """jit(vmap(sim.rollout)) for `cfg`, built once per process."""
    return sim.make_batched_rollout(cfg)


def run_batch(cfg: sim.SimConfig, sc: sim.Scenario, what: str = "walks"):
    """ONE jitted call over the whole flat batch; returns host (Result, Trace), padding removed."""
    n = sc.key.shape[0]
    pad = bucket(n) - n
    padded = jax.tree.map(lambda a: jnp.concatenate([a, jnp.repeat(a[-1:], pad, axis=0)]), sc)
    t0 = time.time()
    with console.status(f"simulating {n} {what} × {cfg.seconds:g} s in one batched call "
                        f"(compiles on first use) …"):  # fmt: skip
        out = jax.block_until_ready(runner(cfg)(padded))
    console.log(f"{n} {what} × {cfg.seconds:g} s simulated in {time.time() - t0:.1f} s")
    return jax.tree.map(lambda a: np.asarray(a)[:n], jax.device_get(out))


# --- analysis -----------------------------------------------------------------------------------


def body_params(genes, load_kg: float = 0.0) -> body.BodyParams:
    p = body.from_genes(jnp.asarray(np.asarray(genes)[: body.NUM_GENES]))
    return p.replace(torso_load_kg=jnp.float32(load_kg))


def body_mass_kg(genes) -> float:
    """Total mass of the unloaded body."""
    return float(sim.body_mass_kg(genes))


def contact_mask(foot_force_n: np.ndarray, weight_n: float) -> np.ndarray:
    """Foot on the ground: normal force above CONTACT_FRACTION of the body weight."""
    return np.asarray(foot_force_n) > CONTACT_FRACTION * weight_n


def intervals(time_s: np.ndarray, mask: np.ndarray) -> list[list[float]]:
    """[[start, end], …] of the runs where `mask` holds; a sample covers (t − Δt, t]."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    t = np.asarray(time_s, float)
    pairs = zip(edges[::2], edges[1::2], strict=True)
    return [[float(t[a] - TRACE_DT_S), float(t[b - 1])] for a, b in pairs]


def walk_summary(r, i: int) -> dict:
    """JSON-ready numbers of walk `i` of a host Result batch."""
    return {
        "seconds_walked": float(r.seconds_walked[i]),
        "fell": bool(r.fell[i] or r.diverged[i]),
        "diverged": bool(r.diverged[i]),
        "distance_m": float(r.distance_m[i]),
        "mean_velocity_m_s": float(r.mean_velocity_m_s[i]),
        "steps_forward": int(r.steps_forward[i]),
        "steps_backward": int(r.steps_backward[i]),
        "torque_integral_nms": float(r.torque_integral_nms[i]),
        "torque_by_joint_nms": [float(x) for x in r.torque_by_joint_nms[i]],  # hip knee ankle L, R
        "torque_cap_integral_nms": float(r.torque_cap_integral_nms[i]),  # ∫Σ motor cap dt
        "mechanical_work_j": float(r.mechanical_work_j[i]),
        "mean_push_force_n": float(r.mean_push_force_n[i]),
    }


def longest_walk(r, idx) -> int:
    """Of the walks `idx`, the one that stayed up longest (the first on ties)."""
    idx = list(idx)
    return idx[int(np.argmax(np.asarray(r.seconds_walked)[idx]))]


def fall_time_s(trace, i: int) -> float | None:
    """Time of the first trace sample at which walk `i` is down, None if it never fell."""
    down = np.flatnonzero(~np.asarray(trace.alive[i], bool))
    return float(trace.time_s[i][down[0]]) if down.size else None


# --- stick figures (native MuJoCo kinematics of body.to_mjcf) ------------------------------------


@dataclasses.dataclass(frozen=True)
class Sticks:
    """Planar drawing data per frame (x, z): capsule ends, waist circle, body COMs and masses."""

    ends_m: np.ndarray  # (T, 7, 2, 2) torso, thigh/shank/foot left, then right: two ends × (x, z)
    waist_m: np.ndarray  # (T, 2)
    waist_radius_m: float
    com_m: np.ndarray  # (T, 7, 2) body COMs (torso incl. its load)
    mass_kg: np.ndarray  # (7,)
    ok: np.ndarray  # (T,) finite state


CAPSULES = (2, 3, 4, 5, 6, 7, 8)  # geom ids of torso, thigh_l, shank_l, foot_l, thigh_r, …
SEG_COLORS = (TORSO_COLOR,) + (LEFT_COLOR,) * 3 + (RIGHT_COLOR,) * 3
SEG_WIDTHS = (6.0, 3.0, 2.4, 2.0, 5.5, 4.5, 3.5)  # left thinner, on top: both legs show
DRAW_ORDER = (0, 4, 5, 6, 1, 2, 3)  # torso, right leg, then left leg


def sticks(genes, qpos: np.ndarray, load_kg: float = 0.0) -> Sticks:
    """Forward kinematics of traced `qpos` (T, 9) with native MuJoCo on the host."""
    m = mujoco.MjModel.from_xml_string(body.to_mjcf(body_params(genes, load_kg)))
    d = mujoco.MjData(m)
    qpos = np.asarray(qpos, np.float64).reshape(-1, body.NQ)
    n = len(qpos)
    ends, waist, com = np.zeros((n, 7, 2, 2)), np.zeros((n, 2)), np.zeros((n, 7, 2))
    ok = np.all(np.isfinite(qpos), axis=1)
    for t in np.flatnonzero(ok):
        d.qpos[:] = qpos[t]
        mujoco.mj_kinematics(m, d)
        for j, g in enumerate(CAPSULES):
            c, axis = d.geom_xpos[g], d.geom_xmat[g].reshape(3, 3)[:, 2]
            h = m.geom_size[g, 1]
            ends[t, j] = np.stack([c - h * axis, c + h * axis])[:, [0, 2]]
        waist[t] = d.geom_xpos[1, [0, 2]]
        com[t] = d.xipos[1:, [0, 2]]
    return Sticks(ends, waist, float(m.geom_size[1, 0]), com, np.array(m.body_mass[1:]), ok)


def draw_biped(ax, s: Sticks, t: int, dx_m: float = 0.0, alpha: float = 1.0, boxes=False):
    """Draw frame `t` of `s` shifted by dx_m; `boxes`: squares at body COMs, area ∝ mass."""
    if not s.ok[t]:
        return
    for j in DRAW_ORDER:
        e = s.ends_m[t, j]
        ax.plot(e[:, 0] + dx_m, e[:, 1], color=SEG_COLORS[j], lw=SEG_WIDTHS[j], alpha=alpha,
                solid_capstyle="round", zorder=2)  # fmt: skip
    w = s.waist_m[t]
    ax.add_patch(plt.Circle((w[0] + dx_m, w[1]), s.waist_radius_m, color=TORSO_COLOR,
                            alpha=0.35 * alpha, lw=0, zorder=1))  # fmt: skip
    if boxes:
        side = 0.05 * np.sqrt(s.mass_kg / s.mass_kg.max()) * 2.0
        for j in range(7):
            c = s.com_m[t, j]
            corner = (c[0] + dx_m - side[j] / 2, c[1] - side[j] / 2)
            ax.add_patch(plt.Rectangle(corner, side[j], side[j], fc="none", ec="crimson", lw=1.2,
                                       zorder=4))  # fmt: skip


def floor(ax, x0: float, x1: float):
    ax.axhline(0.0, color="0.4", lw=1)
    ax.fill_between([x0, x1], -0.05, 0.0, color="0.85", zorder=0)


# --- output -------------------------------------------------------------------------------------


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.generic):
        return _jsonable(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def write_outputs(out: Path, stem: str, data: dict, figures: dict) -> list[Path]:
    """Create --out, save `figures` {filename: Figure}, then `<stem>.json`; returns the paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in figures.items():
        fig.savefig(out / name, dpi=120, bbox_inches="tight")
        plt.close(fig)
        paths.append(out / name)
    data = {**data, "figures": sorted(figures)}
    (out / f"{stem}.json").write_text(json.dumps(_jsonable(data), indent=1) + "\n")
    paths.append(out / f"{stem}.json")
    return paths


def header(prog: str, argv, args, meta: dict, cfg: sim.SimConfig) -> dict:
    """Provenance block every JSON starts with."""
    return {
        "script": prog,
        "command": command(prog, argv),
        "genome": args.genome,
        "genome_meta": meta,
        "seed": args.seed,
        "trials": args.trials,
        "seconds": cfg.seconds,
        "trace_dt_s": TRACE_DT_S,
        "backend": jax.default_backend(),
        "written": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }


def progress(items, what: str):
    """A rich progress bar over `items` (on stderr)."""
    return _track(items, description=what, console=console, transient=True)
