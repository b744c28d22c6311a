"""Fig. 3: strips of the biped walking forward (top) and backward (bottom), and an animated GIF.

    python experiments/gait.py --genome results/champion.npz --velocity 0.2 --seconds 10
    python experiments/gait.py --genome handset --seconds 1 --trials 1 --out /tmp/gait

Forward (+v) and backward (−v) pushes × trials run as ONE batched call; stick figures come from
the traced qpos by native MuJoCo forward kinematics of `body.to_mjcf`. Each strip shows the trial
that stood longest in its direction. Writes gait.png, gait.gif and gait.json into --out.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common as C  # noqa: E402
import imageio.v3 as iio  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tangojax.cli import positive_float, positive_int  # noqa: E402

PROG = "gait.py"
DIRECTIONS = ("forward", "backward")
SPACING_M = 0.45  # strip: each snapshot is shifted this far along the walk for clarity
VIEW_M = 1.0  # GIF: half-width of the view around the hip


def parse(argv):
    p = C.parser(PROG, __doc__, trials=1, seconds=10.0)
    p.add_argument(
        "--velocity",
        type=positive_float,
        default=0.2,
        help="push speed in m/s; forward = +v, backward = −v (default 0.2)",
    )
    p.add_argument(
        "--snapshots", type=positive_int, default=10, help="stick figures per strip (default 10)"
    )
    p.add_argument(
        "--strip-seconds",
        type=positive_float,
        default=3.0,
        help="time span of each strip, from the start (default 3)",
    )
    p.add_argument(
        "--fps", type=positive_int, default=25, help="GIF frames per second (default 25)"
    )
    p.add_argument(
        "--gif-seconds",
        type=positive_float,
        default=10.0,
        help="length of the GIF in simulated seconds (default 10)",
    )
    return p.parse_args(argv)  # fmt: skip


def trace_index(time_s, t: float) -> int:
    """Trace sample nearest to time t."""
    return int(np.clip(np.searchsorted(time_s, t - 1e-9), 0, len(time_s) - 1))


def strip(ax, s, time_s, fall_s, times, sign: float, title: str):
    """Snapshots at `times`, each shifted by sign · SPACING_M; grey after the fall."""
    x0 = s.waist_m[0, 0]
    for k, t in enumerate(times):
        i = trace_index(time_s, t)
        down = fall_s is not None and time_s[i] >= fall_s
        C.draw_biped(ax, s, i, dx_m=sign * k * SPACING_M - x0, alpha=0.3 if down else 1.0)
        ax.text(sign * k * SPACING_M + (s.waist_m[i, 0] - x0), -0.12, f"{time_s[i]:.2f} s",
                ha="center", fontsize=7)  # fmt: skip
    xs = sign * np.arange(len(times)) * SPACING_M
    C.floor(ax, xs.min() - 0.5, xs.max() + 0.5)
    ax.set(xlim=(xs.min() - 0.5, xs.max() + 0.5), ylim=(-0.18, 1.2), title=title, aspect="equal")
    ax.set_yticks([0, 0.5, 1.0])
    ax.set_ylabel("z (m)")
    ax.set_xticks([])


def gif_frames(walks, fps: int, seconds: float) -> list[np.ndarray]:
    """RGB frames of all directions side by side, the camera following each hip."""
    fig, axes = plt.subplots(len(walks), 1, figsize=(5.6, 3.1 * len(walks)), dpi=80)
    fig.subplots_adjust(left=0.08, right=0.98, top=0.94, bottom=0.06, hspace=0.3)
    axes = np.atleast_1d(axes)
    times = np.arange(1, int(round(seconds * fps)) + 1) / fps
    frames = []
    for t in C.progress(times, "rendering GIF frames"):
        for ax, w in zip(axes, walks, strict=True):
            ax.clear()
            i = trace_index(w["time_s"], t)
            hx = w["sticks"].waist_m[i, 0] if w["sticks"].ok[i] else 0.0
            C.floor(ax, hx - 2 * VIEW_M, hx + 2 * VIEW_M)
            C.draw_biped(ax, w["sticks"], i)
            state = "  FELL" if w["fall_s"] is not None and t >= w["fall_s"] else ""
            ax.set(xlim=(hx - VIEW_M, hx + VIEW_M), ylim=(-0.05, 1.2), aspect="equal",
                   title=f"{w['name']} {w['target']:+.2f} m/s   t = {t:5.2f} s{state}")  # fmt: skip
            ax.title.set_fontsize(9)
            ax.tick_params(labelsize=7)
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    return frames


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parse(argv)
    genes, meta = C.load_genome(PROG, args.genome)
    out = C.check_out(PROG, args.out)
    seconds = C.trace_seconds(PROG, args.seconds)
    cfg = C.sim_config(seconds, meta)

    n = args.trials
    keys = np.tile(np.asarray(C.trial_keys(args.seed, n)), (2, 1))
    target = np.repeat(np.array([args.velocity, -args.velocity], np.float32), n)
    res, trace = C.run_batch(cfg, C.scenarios(genes, keys, target, duration_s=cfg.seconds))

    walks = []
    for d, name in enumerate(DIRECTIONS):
        i = C.longest_walk(res, range(d * n, (d + 1) * n))
        walks.append({"name": name, "target": float(target[i]), "trial": i - d * n, "index": i,
                      "time_s": trace.time_s[i], "fall_s": C.fall_time_s(trace, i),
                      "sticks": C.sticks(genes, trace.qpos[i])})  # fmt: skip

    span = min(args.strip_seconds, cfg.seconds)
    times = np.linspace(0.0, span, args.snapshots) if args.snapshots > 1 else np.array([0.0])
    fig, axes = plt.subplots(2, 1, figsize=(max(6.0, 1.0 * args.snapshots), 5.5))
    for ax, w, sign in zip(axes, walks, (1.0, -1.0), strict=True):
        up = "stood to the end" if w["fall_s"] is None else f"fell at {w['fall_s']:.2f} s"
        strip(ax, w["sticks"], w["time_s"], w["fall_s"], times, sign,
              f"walking {w['name']} (push {w['target']:+.2f} m/s, trial {w['trial']}; {up}); "
              f"snapshots shifted {SPACING_M:g} m apart")  # fmt: skip
        ax.title.set_fontsize(9)
    fig.tight_layout()

    gif_s = min(args.gif_seconds, cfg.seconds)
    frames = gif_frames(walks, args.fps, gif_s)
    data = {
        **C.header(PROG, argv, args, meta, cfg),
        "velocity_m_s": args.velocity,
        "strip_times_s": times,
        "gif": {"file": "gait.gif", "fps": args.fps, "frames": len(frames), "seconds": gif_s},
        "walks": {
            name: [{"target_velocity_m_s": float(target[d * n + t]), "trial": t,
                    **C.walk_summary(res, d * n + t)} for t in range(n)]
            for d, name in enumerate(DIRECTIONS)
        },
        "shown": {w["name"]: {"trial": w["trial"], "fell_at_s": w["fall_s"]} for w in walks},
    }  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    iio.imwrite(out / "gait.gif", np.stack(frames), extension=".gif", duration=1000 / args.fps,
                loop=0)  # fmt: skip
    paths = C.write_outputs(out, "gait", data, {"gait.png": fig})
    for w in walks:
        r = C.walk_summary(res, w["index"])
        print(
            f"{w['name']:>8} {w['target']:+.2f} m/s (trial {w['trial']}): up "
            f"{r['seconds_walked']:.2f} s, {r['distance_m']:+.2f} m, steps "
            f"{r['steps_forward']} fwd / {r['steps_backward']} bwd"
        )
    print("wrote " + ", ".join(str(p) for p in [out / "gait.gif", *paths]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
