"""Fig. 5 (§5.2): mean forward steps against internal (eq. 3) and external (eq. 4) noise e.

    python experiments/noise.py --genome results/champion.npz            # paper: 20 trials
    python experiments/noise.py --genome handset --trials 5 --seconds 10

Pushed forward at 0.2 m/s; e = 0, 5, …, 50 %; each trial's forward steps are capped at 100 before
averaging. Every kind × level × trial is ONE batched call of ONE compiled function
(`make_sweep`); trial t uses the same key at every level and kind (common random numbers), so
e = 0 is the same walk as an unperturbed push. "combined" applies both noises at once.
Writes noise.png and noise.json into --out.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common as C  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tangojax import sim  # noqa: E402
from tangojax.cli import fail, positive_float, positive_int  # noqa: E402

PROG = "noise.py"
KINDS = ("internal", "external", "combined")
DEFAULT_LEVELS_PCT = tuple(float(e) for e in range(0, 51, 5))
PAPER = {"steps_at_10_pct": 93, "steps_at_50_pct": 10, "trials": 20, "cap": 100}
STYLE = {"internal": ("tab:blue", "o"), "external": ("tab:green", "s"),
         "combined": ("tab:purple", "^")}  # fmt: skip


def parse(argv):
    p = C.parser(PROG, __doc__, trials=20, seconds=120.0)
    p.add_argument(
        "--velocity",
        type=positive_float,
        default=0.2,
        help="forward push speed in m/s (default 0.2)",
    )
    p.add_argument(
        "--cap",
        type=positive_int,
        default=100,
        help="forward steps counted per trial at most (default 100)",
    )
    p.add_argument(
        "--levels",
        type=C.float_list,
        default=DEFAULT_LEVELS_PCT,
        help="noise levels e in %%, comma-separated (default 0,5,…,50)",
    )
    p.add_argument(
        "--kinds",
        default=",".join(KINDS),
        help="comma-separated subset of internal,external,combined (default all)",
    )
    return p.parse_args(argv)  # fmt: skip


def parse_kinds(text: str) -> tuple[str, ...]:
    kinds = tuple(k.strip() for k in text.split(",") if k.strip())
    bad = [k for k in kinds if k not in KINDS]
    if bad or not kinds or len(set(kinds)) != len(kinds):
        fail(PROG, f"argument --kinds: {text!r} must be distinct names from {','.join(KINDS)}")
    return kinds


def make_sweep(cfg: sim.SimConfig):
    """The ONE compiled function that runs every kind × level × trial: jit(vmap(sim.rollout))."""
    return C.runner(cfg)


def sweep_scenarios(genes, levels_pct, kinds, trials, velocity_m_s, seed, cfg) -> sim.Scenario:
    """Flat batch, index = (kind · levels + level) · trials + trial."""
    e = np.asarray(levels_pct, np.float32) / 100.0
    internal = np.concatenate([e if k in ("internal", "combined") else 0 * e for k in kinds])
    external = np.concatenate([e if k in ("external", "combined") else 0 * e for k in kinds])
    keys = np.tile(np.asarray(C.trial_keys(seed, trials)), (len(kinds) * len(e), 1))
    return C.scenarios(genes, keys, velocity_m_s, np.repeat(internal, trials),
                       np.repeat(external, trials), duration_s=cfg.seconds)  # fmt: skip


def curves(res, levels_pct, kinds, trials, cap) -> dict:
    """Per kind: per-level trial numbers and the mean of the capped forward steps."""
    shape = (len(kinds), len(levels_pct), trials)
    get = lambda a: np.asarray(a).reshape(shape)  # noqa: E731
    fwd, bwd = get(res.steps_forward), get(res.steps_backward)
    capped = np.minimum(fwd, cap)
    fell = get(res.fell) | get(res.diverged)
    out = {}
    for k, kind in enumerate(kinds):
        out[kind] = {
            "mean_steps_capped": capped[k].mean(axis=1),
            "sem_steps_capped": capped[k].std(axis=1) / np.sqrt(trials),
            "steps_forward": fwd[k],
            "steps_capped": capped[k],
            "steps_backward": bwd[k],
            "seconds_walked": get(res.seconds_walked)[k],
            "distance_m": get(res.distance_m)[k],
            "fell_fraction": fell[k].mean(axis=1),
        }
    return out


def at_level(curve: dict, levels_pct, pct: float) -> float | None:
    """Mean capped steps of `curve` at noise `pct` %, None if that level was not run."""
    hit = [i for i, e in enumerate(levels_pct) if np.isclose(e, pct)]
    return float(curve["mean_steps_capped"][hit[0]]) if hit else None


def plot(data: dict):
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(6.5, 6.5), sharex=True,
                                 gridspec_kw={"height_ratios": [2, 1]})  # fmt: skip
    e = np.asarray(data["levels_pct"])
    for kind, c in data["curves"].items():
        color, marker = STYLE[kind]
        ax.errorbar(e, c["mean_steps_capped"], yerr=c["sem_steps_capped"], color=color,
                    marker=marker, capsize=3, label=f"{kind} noise")  # fmt: skip
        bx.plot(e, np.mean(c["seconds_walked"], axis=1), color=color, marker=marker, ms=4)
    if data["cap"] >= PAPER["steps_at_10_pct"]:
        ax.scatter([10, 50], [PAPER["steps_at_10_pct"], PAPER["steps_at_50_pct"]], marker="*",
                   s=120, color="k", zorder=5, label="paper (10 %: 93, 50 %: 10)")  # fmt: skip
    ax.axhline(data["cap"], ls=":", color="0.5", lw=1)
    ax.set(ylabel=f"mean forward steps (capped at {data['cap']})", ylim=(0, data["cap"] * 1.08),
           title=f"robustness: {data['trials']} trials per level, push "
                 f"{data['velocity_m_s']:g} m/s, {data['seconds']:g} s walks")  # fmt: skip
    ax.title.set_fontsize(9)
    ax.legend(fontsize=8)
    bx.set(xlabel="noise e (%)", ylabel="mean time up (s)", ylim=(0, data["seconds"] * 1.05))
    for a in (ax, bx):
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parse(argv)
    kinds = parse_kinds(args.kinds)
    if any(e < 0 for e in args.levels):
        fail(PROG, f"argument --levels: noise levels must be ≥ 0, got {args.levels}")
    genes, meta = C.load_genome(PROG, args.genome)
    out = C.check_out(PROG, args.out)
    cfg = C.sim_config(C.trace_seconds(PROG, args.seconds), meta)

    sc = sweep_scenarios(genes, args.levels, kinds, args.trials, args.velocity, args.seed, cfg)
    res, _ = C.run_batch(cfg, sc, what="noisy walks")
    cv = curves(res, args.levels, kinds, args.trials, args.cap)
    data = {
        **C.header(PROG, argv, args, meta, cfg),
        "velocity_m_s": args.velocity,
        "cap": args.cap,
        "levels_pct": list(args.levels),
        "kinds": list(kinds),
        "index": "(kind · levels + level) · trials + trial; trial t uses key split(seed)[t]",
        "curves": cv,
        "summary": {k: {f"at_{p}_pct": at_level(cv[k], args.levels, p) for p in (0, 10, 50)}
                    for k in kinds},
        "paper": PAPER,
    }  # fmt: skip
    paths = C.write_outputs(out, "noise", data, {"noise.png": plot(data)})
    for k in kinds:
        m = " ".join(f"{v:.1f}" for v in cv[k]["mean_steps_capped"])
        print(
            f"{k:>8}: mean forward steps (capped {args.cap}) at e = "
            f"{','.join(f'{e:g}' for e in args.levels)} %: {m}"
        )
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
