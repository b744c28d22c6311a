"""Fig. 4: desired against actual velocity (left) and foot-contact timing at three speeds (right).

    python experiments/velocity.py --genome results/champion.npz --trials 10 --seconds 20
    python experiments/velocity.py --genome handset --trials 1 --seconds 1 --velocities=-0.2,0.2

All desired velocities × trials are ONE batched call. Actual velocity = hip displacement / time
walked (`Result.mean_velocity_m_s`); the plot shows its absolute value, as in the paper. Contact
bars come from the traced foot forces (> 10 % of body weight = contact) of the longest-standing
trial at each timing speed. Writes velocity.png and velocity.json into --out.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common as C  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tangojax import sim  # noqa: E402

PROG = "velocity.py"
DEFAULT_VELOCITIES = tuple(float(v) for v in np.round(np.linspace(-0.4, 0.4, 17), 3))
DEFAULT_TIMING = (0.1, 0.2, 0.3)
TIMING_WINDOW_S = 4.0  # contact bars show the first this-many seconds


def parse(argv):
    p = C.parser(PROG, __doc__, trials=3, seconds=10.0)
    p.add_argument(
        "--velocities",
        type=C.float_list,
        default=DEFAULT_VELOCITIES,
        help="desired velocities in m/s, comma-separated (default −0.4 … 0.4 by 0.05)",
    )
    p.add_argument(
        "--timing",
        type=C.float_list,
        default=DEFAULT_TIMING,
        help="velocities (m/s) of the contact-timing panel (default 0.1,0.2,0.3)",
    )
    return p.parse_args(argv)  # fmt: skip


def conditions(velocities, timing) -> tuple[float, ...]:
    """The sweep velocities, then any timing velocity not already among them."""
    extra = [v for v in timing if not np.any(np.isclose(v, velocities))]
    return tuple(velocities) + tuple(extra)


def scenarios(genes, all_v, trials, seed, cfg: sim.SimConfig) -> sim.Scenario:
    """Flat batch, index = velocity · trials + trial."""
    keys = np.tile(np.asarray(C.trial_keys(seed, trials)), (len(all_v), 1))
    target = np.repeat(np.asarray(all_v, np.float32), trials)
    return C.scenarios(genes, keys, target, duration_s=cfg.seconds)


def foot_timing(trace, i: int, weight_n: float) -> dict:
    """Contact intervals, duty factor and touchdowns of both feet of walk `i` while it stood."""
    t, alive = trace.time_s[i], trace.alive[i].astype(bool)
    feet = {}
    for f, name in enumerate(("left", "right")):
        on = C.contact_mask(trace.foot_force_n[i][:, f], weight_n) & alive
        iv = C.intervals(t, on)
        feet[name] = {
            "contact_intervals_s": iv,
            "duty_factor": float(on.sum() / max(alive.sum(), 1)),
            "touchdowns": sum(1 for a, _ in iv if a > C.TRACE_DT_S / 2),  # not the start
        }
    return feet


def plot(data: dict, window_s: float):
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.5), gridspec_kw={"width_ratios": [1, 1.3]})
    sw = data["sweep"]
    v = np.array([c["desired_m_s"] for c in sw])
    a = [np.abs([w["mean_velocity_m_s"] for w in c["walks"]]) for c in sw]
    fell = [np.array([w["fell"] for w in c["walks"]]) for c in sw]
    for x, y, f in zip(v, a, fell, strict=True):
        ax.scatter(np.full(f.sum(), x), y[f], s=18, fc="none", ec="tab:red", lw=1)
        ax.scatter(np.full((~f).sum(), x), y[~f], s=18, color="tab:blue", alpha=0.7)
    ax.errorbar(v, [y.mean() for y in a], yerr=[y.std() for y in a], color="k", lw=1.5,
                capsize=3, label="mean ± sd")  # fmt: skip
    lim = max(0.05, np.abs(v).max())
    ax.plot([-lim, 0, lim], [lim, 0, lim], ":", color="0.5", label="|actual| = |desired|")
    ax.scatter([], [], s=18, color="tab:blue", label="walk (stood)")
    ax.scatter([], [], s=18, fc="none", ec="tab:red", label="walk (fell)")
    ax.set(xlabel="desired velocity (m/s)", ylabel="|actual velocity| (m/s)",
           title=f"desired vs actual velocity ({data['trials']} trials each)")  # fmt: skip
    ax.legend(fontsize=8, loc="upper center")
    ax.grid(alpha=0.3)

    rows = data["timing"]
    for k, row in enumerate(rows):
        for f, (name, color) in enumerate((("left", C.LEFT_COLOR), ("right", C.RIGHT_COLOR))):
            y = (len(rows) - 1 - k) * 3 + (1 - f)
            end = min(window_s, row["seconds_walked"])
            bx.broken_barh([(0, end)], (y - 0.4, 0.8), color=color, alpha=0.15)
            iv = [(s, min(e, window_s) - s) for s, e in row["feet"][name]["contact_intervals_s"]
                  if s < window_s]  # fmt: skip
            bx.broken_barh(iv, (y - 0.4, 0.8), color=color)
            if end < window_s:
                bx.broken_barh([(end, window_s - end)], (y - 0.4, 0.8), fc="none", ec="0.6",
                               hatch="///", lw=0)  # fmt: skip
        bx.text(window_s * 1.01, (len(rows) - 1 - k) * 3 + 0.5, f"{row['desired_m_s']:g} m/s",
                va="center", fontsize=9)  # fmt: skip
    ticks = [(len(rows) - 1 - k) * 3 + (1 - f) for k in range(len(rows)) for f in (0, 1)]
    bx.set_yticks(ticks, ["left", "right"] * len(rows))
    bx.set(
        xlim=(0, window_s * 1.12),
        xlabel="time (s)",
        title="foot contact (solid = on the ground, pale = in the air, hatched = fallen)",
    )
    bx.title.set_fontsize(9)
    fig.tight_layout()
    return fig


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parse(argv)
    genes, meta = C.load_genome(PROG, args.genome)
    out = C.check_out(PROG, args.out)
    seconds = C.trace_seconds(PROG, args.seconds)
    cfg = C.sim_config(seconds, meta)
    all_v = conditions(args.velocities, args.timing)

    res, trace = C.run_batch(cfg, scenarios(genes, all_v, args.trials, args.seed, cfg))
    weight_n = C.body_mass_kg(genes) * sim.GRAVITY_M_S2
    n = args.trials
    sweep = []
    for j, v in enumerate(args.velocities):
        walks = [C.walk_summary(res, j * n + t) for t in range(n)]
        absv = np.abs([w["mean_velocity_m_s"] for w in walks])
        sweep.append({"desired_m_s": v, "walks": walks, "mean_abs_actual_m_s": absv.mean(),
                      "std_abs_actual_m_s": absv.std(),
                      "mean_push_force_n": np.mean([w["mean_push_force_n"] for w in walks]),
                      "fell_fraction": np.mean([w["fell"] for w in walks])})  # fmt: skip
    timing = []
    for v in args.timing:
        j = int(np.flatnonzero(np.isclose(v, all_v))[0])
        i = C.longest_walk(res, range(j * n, (j + 1) * n))
        timing.append({"desired_m_s": v, "trial": i - j * n, **C.walk_summary(res, i),
                       "feet": foot_timing(trace, i, weight_n)})  # fmt: skip
    err = np.concatenate([np.abs([w["mean_velocity_m_s"] for w in c["walks"]])
                          - abs(c["desired_m_s"]) for c in sweep])  # fmt: skip
    data = {
        **C.header(PROG, argv, args, meta, cfg),
        "velocities_m_s": list(args.velocities),
        "timing_velocities_m_s": list(args.timing),
        "contact_threshold_n": C.CONTACT_FRACTION * weight_n,
        "velocity_measure": "hip displacement / seconds walked (Result.mean_velocity_m_s)",
        "sweep": sweep,
        "timing": timing,
        "summary": {
            "rms_abs_velocity_error_m_s": float(np.sqrt(np.mean(err**2))),
            "fell_fraction": float(np.mean([c["fell_fraction"] for c in sweep])),
            "mean_seconds_walked": float(
                np.mean([w["seconds_walked"] for c in sweep for w in c["walks"]])
            ),  # fmt: skip
        },
    }
    window = min(TIMING_WINDOW_S, cfg.seconds)
    paths = C.write_outputs(out, "velocity", data, {"velocity.png": plot(data, window)})
    s = data["summary"]
    print(
        f"{len(args.velocities)} velocities × {n} trials, {cfg.seconds:g} s: RMS | |v| − "
        f"|v_desired| | = {s['rms_abs_velocity_error_m_s']:.3f} m/s, fell "
        f"{100 * s['fell_fraction']:.0f} %, mean time up {s['mean_seconds_walked']:.2f} s"
    )
    for row in timing:
        f = row["feet"]
        print(
            f"  {row['desired_m_s']:+.2f} m/s: duty factor L {f['left']['duty_factor']:.2f} "
            f"R {f['right']['duty_factor']:.2f}, touchdowns L {f['left']['touchdowns']} "
            f"R {f['right']['touchdowns']}, up {row['seconds_walked']:.2f} s"
        )
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
