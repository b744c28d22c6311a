"""Fig. 6 (§5.3): torque needed to carry 0–200 % of the body's mass on the torso over 60 m.

    python experiments/load.py --run runs/tango                     # +200 generations, then walk
    python experiments/load.py --run runs/tango --extra-generations 0
    python experiments/load.py --genome handset --distance 2.5 --trials 1

With --run DIR the evolution in DIR is first continued for --extra-generations by resuming its
checkpoint through experiments/tango.py (same settings as the run's config.json), and the new
champion.npz walks; otherwise --genome walks. 20 walks (× --trials) from 0 % to 200 % extra load,
pushed to 0.25 m/s, run as ONE batched call for distance / velocity seconds (--seconds
overrides). A walk that fell or did not cover the distance has its totals normalised per metre
walked (× distance); the JSON says which. Writes load.png and load.json into --out.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _common as C  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tangojax import body, sim  # noqa: E402
from tangojax.cli import (  # noqa: E402
    add_push_point_flag,
    fail,
    nonneg_float,
    nonneg_int,
    positive_float,
    positive_int,
)

PROG = "load.py"
PAPER = {"torque_0_pct_kg_m": 193, "torque_200_pct_kg_m": 292, "ratio": 292 / 193,
         "body_mass_kg": 42, "torso_mass_kg": 32, "distance_m": 60,
         "velocity_m_s": 0.25}  # fmt: skip
REACHED_TOLERANCE = 0.02  # a walk "covered the distance" within ±2 %
MIN_DISTANCE_M = 0.5  # below this a per-metre figure is meaningless: reported as null
DROP_FLAGS = {"--out": 1, "--generations": 1, "--resume": 0, "--force": 0}


def parse(argv):
    p = C.parser(PROG, __doc__, trials=1, seconds="distance / velocity", genome_required=False)
    p.add_argument(
        "--run",
        default=None,
        help="evolution folder of experiments/tango.py (config.json, checkpoints/)",
    )
    p.add_argument(
        "--extra-generations",
        type=nonneg_int,
        default=200,
        help="with --run: generations to evolve further first (default 200)",
    )
    p.add_argument(
        "--velocity",
        type=positive_float,
        default=0.25,
        help="forward push speed in m/s (default 0.25)",
    )
    p.add_argument(
        "--distance",
        type=positive_float,
        default=60.0,
        help="distance to walk in m; walks last distance / velocity (default 60)",
    )
    p.add_argument(
        "--max-load",
        type=nonneg_float,
        default=200.0,
        help="largest extra torso load in %% of the body's mass (default 200)",
    )
    p.add_argument(
        "--walks",
        type=positive_int,
        default=20,
        help="load levels from 0 to --max-load (default 20)",
    )
    add_push_point_flag(p)
    return p.parse_args(argv)  # fmt: skip


# --- continuing the evolution ---------------------------------------------------------------------


def resume_argv(saved_argv, run_dir, generations: int) -> list[str]:
    """tango.py argv that resumes `run_dir` up to `generations`, other settings as saved."""
    out, it = [], iter(saved_argv)
    for a in it:
        name = a.split("=", 1)[0]
        if name in DROP_FLAGS:
            if "=" not in a:
                for _ in range(DROP_FLAGS[name]):
                    next(it, None)
            continue
        out.append(a)
    return out + ["--out", str(run_dir), "--resume", "--generations", str(generations)]


def check_run(run: str, extra: int) -> tuple[Path, int]:
    """Refuse a --run folder that cannot be resumed (or has no champion); returns (dir, gen)."""
    from tangojax import checkpoint, evolve

    d = Path(run)
    if not d.is_dir():
        fail(PROG, f"argument --run: {run} is not a folder")
    if not (d / "config.json").is_file():
        fail(PROG, f"argument --run: {run} has no config.json (not an experiments/tango.py run)")
    try:
        gen = checkpoint.latest_generation(d / evolve.CHECKPOINT_DIR)
    except Exception as exc:  # an unreadable orbax folder
        fail(PROG, f"argument --run: cannot read {d / evolve.CHECKPOINT_DIR} ({exc})")
    if gen is None and extra > 0:
        fail(PROG, f"argument --run: no checkpoint in {d / evolve.CHECKPOINT_DIR} to resume")
    if extra == 0 and not (d / evolve.CHAMPION_FILE).is_file():
        fail(PROG, f"argument --run: {run} has no {evolve.CHAMPION_FILE}")
    return d, int(gen or 0)


def evolve_more(run_dir: Path, gen: int, extra: int) -> dict:
    """Resume the run for `extra` generations via experiments/tango.py; returns provenance."""
    import tango

    saved = json.loads((run_dir / "config.json").read_text()).get("argv", [])
    argv = resume_argv(saved, run_dir, gen + extra)
    C.console.log(f"continuing {run_dir} from generation {gen} to {gen + extra}")
    rc = tango.main(argv)
    if rc != 0:
        fail(PROG, f"argument --run: resuming {run_dir} failed (tango.py exit {rc})", code=1)
    return {"run": str(run_dir), "from_generation": gen, "to_generation": gen + extra,
            "command": C.command("tango.py", argv)}  # fmt: skip


# --- the loaded walks ---------------------------------------------------------------------------


def load_scenarios(genes, load_kg, trials, velocity_m_s, seed, cfg) -> sim.Scenario:
    """Flat batch, index = walk · trials + trial."""
    keys = np.tile(np.asarray(C.trial_keys(seed, trials)), (len(load_kg), 1))
    return C.scenarios(genes, keys, velocity_m_s, load_kg=np.repeat(load_kg, trials),
                       duration_s=cfg.seconds)  # fmt: skip


def over_distance(total: float, walked_m: float, distance_m: float) -> float | None:
    """`total` scaled to `distance_m` by the distance walked (None if it hardly moved)."""
    return total / walked_m * distance_m if walked_m >= MIN_DISTANCE_M else None


JOINTS = body.LEG_JOINTS  # sim.Result.torque_by_joint_nms: these of the left leg, then the right


def walk_row(res, i: int, distance_m: float) -> dict:
    w = C.walk_summary(res, i)
    reached = not w["fell"] and abs(w["distance_m"] - distance_m) <= REACHED_TOLERANCE * distance_m

    def over(total):  # as walked if it covered the distance, else per metre walked × distance
        return total if reached else over_distance(total, w["distance_m"], distance_m)

    bj = w["torque_by_joint_nms"]  # hip, knee, ankle left, then right: both legs together
    joints = {j: over(bj[k] + bj[k + 3]) for k, j in enumerate(JOINTS)}
    return {
        **w,
        "covered_distance": reached,
        "normalised_per_m": not reached,
        "torque_over_distance_nms": over(w["torque_integral_nms"]),
        "torque_by_joint_over_distance_nms": None if joints["hip"] is None else joints,
        "torque_cap_over_distance_nms": over(w["torque_cap_integral_nms"]),
        "work_over_distance_j": over(w["mechanical_work_j"]),
    }


def joint_means(rows) -> dict | None:
    """Mean over the walks of each joint's (both legs') torque over the distance."""
    rows = [r["torque_by_joint_over_distance_nms"] for r in rows]
    rows = [r for r in rows if r is not None]
    return {j: float(np.mean([r[j] for r in rows])) for j in JOINTS} if rows else None


def load_level(res, idx, pct: float, load_kg: float, torso_kg: float, distance_m: float):
    """JSON of one load level: its walks `idx` and their means."""
    rows = [walk_row(res, i, distance_m) for i in idx]
    mean = lambda k: float(np.mean([r[k] for r in rows]))  # noqa: E731
    return {
        "load_pct": pct, "load_kg": load_kg, "torso_mass_kg": torso_kg,
        "torque_over_distance_nms": mean_or_none([r["torque_over_distance_nms"] for r in rows]),
        "torque_by_joint_over_distance_nms": joint_means(rows),
        "torque_cap_over_distance_nms": mean_or_none([r["torque_cap_over_distance_nms"]
                                                      for r in rows]),
        "work_over_distance_j": mean_or_none([r["work_over_distance_j"] for r in rows]),
        "mean_distance_m": mean("distance_m"),
        "mean_seconds_walked": mean("seconds_walked"),
        "mean_torque_integral_nms": mean("torque_integral_nms"),
        "mean_mechanical_work_j": mean("mechanical_work_j"),
        "any_normalised": any(r["normalised_per_m"] for r in rows),
        "walks": rows,
    }  # fmt: skip


def torso_mass_kg(genes, load_kg: float) -> float:
    """Waist + torso + load: the paper's "torso" (32 kg of the nominal 42 kg body)."""
    p = C.body_params(genes)
    return float(p.waist_mass_kg + p.torso_mass_kg) + load_kg


def joint_ratios(first: dict, last: dict) -> dict | None:
    a, b = (x["torque_by_joint_over_distance_nms"] for x in (first, last))
    return None if a is None or b is None else {j: ratio(b[j], a[j]) for j in JOINTS}


def mean_or_none(vals):
    vals = [v for v in vals if v is not None]
    return float(np.mean(vals)) if vals else None


def ratio(a, b):
    return None if a is None or b is None or b == 0 else a / b


def plot(data: dict, s, t: int):
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(14, 4.5),
                                     gridspec_kw={"width_ratios": [0.7, 1, 1]})  # fmt: skip
    C.draw_biped(ax, s, t, dx_m=-s.waist_m[t, 0], boxes=True)
    C.floor(ax, -0.6, 0.6)
    last = data["loads"][-1]
    ax.set(xlim=(-0.6, 0.6), ylim=(-0.05, 1.25), aspect="equal",
           title=f"carrying {last['load_pct']:.0f} % ({last['load_kg']:.0f} kg)\n"
                 "boxes: segment masses (area ∝ mass)")  # fmt: skip
    ax.title.set_fontsize(9)
    kg = np.array([r["load_kg"] for r in data["loads"]])
    series = (("torque_over_distance_nms", "torque_integral_nms", bx, "torque ∫Σ|τ|dt (N·m·s)",
               "tab:blue"), ("work_over_distance_j", "mechanical_work_j", bx.twinx(),
                             "work ∫Σ|τω|dt (J)", "tab:red"))  # fmt: skip
    for key, raw_key, axis, label, color in series:
        y = np.array([np.nan if r[key] is None else r[key] for r in data["loads"]], float)
        raw = np.array([np.mean([w[raw_key] for w in r["walks"]]) for r in data["loads"]])
        norm = np.array([r["any_normalised"] for r in data["loads"]])
        axis.plot(kg, raw, ls="--", color=color, lw=1, alpha=0.6)
        axis.plot(kg, y, color=color, lw=1)
        axis.scatter(kg[~norm], y[~norm], color=color, s=20)
        axis.scatter(kg[norm], y[norm], fc="none", ec=color, s=20)
        axis.set_ylabel(label, color=color)
        rel = y / y[0] if np.isfinite(y[0]) and y[0] else np.full_like(y, np.nan)
        cx.plot(kg, rel, color=color, marker="o", ms=3, label=label.split(" ")[0] + " (ours)")
    if not np.isfinite([r["torque_over_distance_nms"] or np.nan for r in data["loads"]]).any():
        cx.text(0.5, 0.5, f"no walk covered ≥ {MIN_DISTANCE_M:g} m:\nno per-metre figures",
                transform=cx.transAxes, ha="center", color="tab:red")  # fmt: skip
    bx.set(xlabel="extra load carried (kg)",
           title=f"over {data['distance_m']:g} m at {data['velocity_m_s']:g} m/s (solid; hollow ="
                 " normalised per metre walked; dashed = totals as walked)")  # fmt: skip
    bx.title.set_fontsize(8)
    body_kg = data["body_mass_kg"]
    cx.plot([0, 2 * body_kg], [1.0, PAPER["ratio"]], "k*--", ms=10, label="paper (193 → 292 kg·m)")
    cx.set(
        xlabel="extra load carried (kg)",
        ylabel="relative to no load",
        title="cost of carrying, relative to 0 %",
    )
    cx.title.set_fontsize(9)
    cx.legend(fontsize=8)
    cx.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parse(argv)
    if args.genome is not None and args.run is not None:
        fail(PROG, "argument --run: not allowed with --genome (the run's champion walks)")
    if args.genome is None and args.run is None:
        fail(PROG, "argument --genome: required unless --run DIR is given")
    if args.run is not None:
        run_dir, gen = check_run(args.run, args.extra_generations)
    else:
        genes, meta = C.load_genome(PROG, args.genome)
    out = C.check_out(PROG, args.out)
    seconds = C.trace_seconds(PROG, args.seconds or args.distance / args.velocity)

    evolution = None
    if args.run is not None:
        from tangojax import evolve

        if args.extra_generations > 0:
            evolution = evolve_more(run_dir, gen, args.extra_generations)
        args.genome = str(run_dir / evolve.CHAMPION_FILE)
        genes, meta = C.load_genome(PROG, args.genome)
    cfg = C.sim_config(seconds, meta, push_point=args.push_point)

    body_kg = C.body_mass_kg(genes)
    pct = np.linspace(0.0, args.max_load, args.walks)
    # in float64, then float32: sim.load_kg's float32 product differs by ≤ 8e-6 kg, and that
    # moves the chaotic loaded walks (torque over 60 m by up to 0.19 %)
    load_kg = (pct / 100.0 * body_kg).astype(np.float32)
    n = args.trials
    sc = load_scenarios(genes, load_kg, n, args.velocity, args.seed, cfg)
    res, trace = C.run_batch(cfg, sc, what="loaded walks")

    loads = [load_level(res, range(w * n, (w + 1) * n), float(pct[w]), float(load_kg[w]),
                        torso_mass_kg(genes, float(load_kg[w])), args.distance)
             for w in range(args.walks)]  # fmt: skip
    first, last = loads[0], loads[-1]
    data = {
        **C.header(PROG, argv, args, meta, cfg),
        "evolution": evolution,
        "push_point": cfg.push_point,
        "velocity_m_s": args.velocity,
        "distance_m": args.distance,
        "body_mass_kg": body_kg,
        "torso_mass_kg": first["torso_mass_kg"],
        "index": "walk · trials + trial; trial t uses key split(seed)[t] at every load",
        "normalisation": f"walks that fell or ended > {100 * REACHED_TOLERANCE:g} % off "
                         f"{args.distance:g} m: totals / metres walked × {args.distance:g} m "
                         f"(null below {MIN_DISTANCE_M:g} m walked)",
        "min_distance_m": MIN_DISTANCE_M,
        "loads": loads,
        "summary": {
            "max_load_pct": last["load_pct"],
            "torque_ratio_max_vs_0": ratio(last["torque_over_distance_nms"],
                                           first["torque_over_distance_nms"]),
            "work_ratio_max_vs_0": ratio(last["work_over_distance_j"],
                                         first["work_over_distance_j"]),
            "torque_by_joint_ratio_max_vs_0": joint_ratios(first, last),
            # the same walks priced by the torque the network made available (Fig. 2's maximum
            # torque input; §5.3 does not say which of the two its "torque" is)
            "torque_cap_ratio_max_vs_0": ratio(last["torque_cap_over_distance_nms"],
                                               first["torque_cap_over_distance_nms"]),
            "any_normalised": any(r["any_normalised"] for r in loads),
            "all_covered_distance": all(x["covered_distance"] for r in loads for x in r["walks"]),
        },
        "paper": PAPER,
    }  # fmt: skip
    i = C.longest_walk(res, range((args.walks - 1) * n, args.walks * n))
    up = np.flatnonzero(trace.alive[i]) if trace.alive[i].any() else np.array([0])
    s = C.sticks(genes, trace.qpos[i], float(load_kg[-1]))
    paths = C.write_outputs(out, "load", data, {"load.png": plot(data, s, int(up[len(up) // 2]))})
    sm = data["summary"]
    fmt = lambda v: "n/a" if v is None else f"{v:.3f}"  # noqa: E731
    print(
        f"body {body_kg:.1f} kg; {args.walks} loads 0–{args.max_load:g} % × {n} trials over "
        f"{args.distance:g} m at {args.velocity:g} m/s ({cfg.seconds:g} s), pushed at the "
        f"{'hip' if cfg.push_point == 'hip' else 'torso COM'}"
    )
    print(
        f"  torque {fmt(first['torque_over_distance_nms'])} → "
        f"{fmt(last['torque_over_distance_nms'])} N·m·s: ratio "
        f"{fmt(sm['torque_ratio_max_vs_0'])} (paper {PAPER['ratio']:.3f}); work ratio "
        f"{fmt(sm['work_ratio_max_vs_0'])}; walked {first['mean_distance_m']:.2f} m at 0 %, "
        f"{last['mean_distance_m']:.2f} m at {last['load_pct']:g} %"
        + (
            " (normalised per metre)"
            if sm["torque_ratio_max_vs_0"] and sm["any_normalised"]
            else ""
        )
    )
    a, b = first["torque_by_joint_over_distance_nms"], last["torque_by_joint_over_distance_nms"]
    if a and b:
        print("  by joint (both legs), 0 % → " + f"{last['load_pct']:g} %: " + "; ".join(
            f"{j} {a[j]:.0f} → {b[j]:.0f} ({fmt(sm['torque_by_joint_ratio_max_vs_0'][j])}×)"
            for j in JOINTS))  # fmt: skip
    print(
        f"  torque cap (the motors' maximum torque, Fig. 2) "
        f"{fmt(first['torque_cap_over_distance_nms'])} → "
        f"{fmt(last['torque_cap_over_distance_nms'])} N·m·s: ratio "
        f"{fmt(sm['torque_cap_ratio_max_vs_0'])}"
    )
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
