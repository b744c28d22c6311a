"""Greedy single-gene search from one genome: after evolution, climb toward heavier loads while
keeping the push speeds (results/EVOLUTION.md, session 13).

    python experiments/climb.py --genome results/probes/g265_ankle150_gainAV.npz \\
        --loads 150 175 200 --out runs/climb --steps 8

Each step walks the genome and every single-gene nudge of ±D (experiments/variants.py's
`nudge_rows`) in one batched call, on these conditions: the unloaded pushes of --velocities
(default ±0.1, ±0.2, ±0.3 m/s and 0) and a forward push of --load-velocity with each of
--loads % of the body's own mass on its torso (as experiments/load.py). A walk scores the
fraction of --seconds it stays up; a variant scores the mean over conditions of its worst trial
(higher is better). With --speed-tolerance F an unloaded walk pushed at v ≠ 0 also has to walk
its speed: its fraction up is multiplied by min(1, F·|v| / |actual − v|), actual = hip
displacement / time walked (velocity.py's measure), so it counts in full within F·|v| of the
target (#10's velocity test: F = 0.3) and at half at twice that error. The best nudge is kept if it
beats the current genome's score and makes no unloaded speed's worst trial shorter; else the
search stops. --seed picks the trial keys: keep it apart from the test scripts' (velocity.py,
load.py: seed 0) so the tests stay unseen.

Writes to --out after every kept step (atomically): genome.npz (the current genome, its walk
settings recorded as tango.py records them) and climb.json (every step: gene, from → to, score,
seconds up per condition). It stops after --steps kept steps, when no nudge beats the genome,
or when the genome's worst trial is up the whole walk in every condition (score 1).

With --torque-load P it climbs toward Fig. 6's torque ratio instead (session 14): two more
conditions walk at --load-velocity with 0 % and P % loads, and a variant's ratio is its mean
torque per metre walked (∫Σ|τ|dt / distance) at P % over that at 0 % (lower is better). The
nudge kept is the one of lowest ratio among those that stay up in every condition as long as the
current genome, lower the loaded torque per metre by > 0.1 % and keep the unloaded one at most
the start genome's (`torque_ranked`): the ratio falls by carrying the load more cheaply, never by
walking unloaded dearer. --combine K then walks the best K such nudges applied together (2, 3, …
of them, one batched call) and keeps the best of those if it beats the single one. It stops when
no nudge may be kept.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

try:
    import tangojax  # noqa: F401
except ImportError:  # running from a checkout without `pip install -e .`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tangojax.cli import (  # noqa: E402
    Parser,
    add_walk_flags,
    any_float,
    fail,
    nonneg_int,
    positive_float,
    positive_int,
    walk_flags,
)

PROG = "climb.py"


def conditions(velocities, loads_pct, load_velocity) -> tuple[list, list]:
    """(push m/s, load %) per condition: the unloaded speeds first, then the loaded walks."""
    v = [float(x) for x in velocities] + [float(load_velocity)] * len(loads_pct)
    return v, [0.0] * len(velocities) + [float(x) for x in loads_pct]


def speed_accuracy(mean_v_m_s, velocities, n_speeds: int, tolerance: float | None):
    """(variant, condition, trial) factor in (0, 1] on each walk's fraction up: min(1, F·|v| /
    |actual − v|) for the first `n_speeds` conditions (the unloaded pushes) with v ≠ 0, else 1;
    all 1 without a `tolerance` F. `mean_v_m_s` (variant, condition, trial) signed m/s."""
    import numpy as np

    mean_v = np.asarray(mean_v_m_s, float)
    out = np.ones_like(mean_v)
    if tolerance is None:
        return out
    v = np.asarray(velocities, float)[:n_speeds]
    band = tolerance * np.abs(v)[None, :, None]  # m/s
    err = np.abs(mean_v[:, :n_speeds] - v[None, :, None])
    acc = np.minimum(1.0, band / np.maximum(err, 1e-9))
    out[:, :n_speeds] = np.where(band > 0, acc, 1.0)
    return out


def scores(up_s, seconds: float, n_speeds: int, accuracy=None):
    """(variants,) mean over conditions of the worst trial's fraction up (times its
    `speed_accuracy`, if given), and (variants, speeds) the unloaded speeds' worst trial in s;
    `up_s` and `accuracy` (variant, condition, trial)."""
    frac = up_s / seconds if accuracy is None else up_s / seconds * accuracy
    return frac.min(axis=2).mean(axis=1), up_s.min(axis=2)[:, :n_speeds]


def torque_per_m(torque_nms, distance_m):
    """(variants, condition) mean over trials of ∫Σ|τ|dt per metre walked, N·m·s/m; inputs
    (variant, condition, trial). A trial that hardly moved (< 1 cm) counts as infinite."""
    import numpy as np

    d = np.abs(distance_m)
    per_m = np.where(d > 0.01, torque_nms / np.maximum(d, 0.01), np.inf)
    return per_m.mean(axis=2)


def torque_ratio(per_m):
    """(rows,) torque per metre at P % over that at 0 % from `per_m` (rows, 0 % / P %); infinite
    where either is not finite, so a variant that stood still unloaded never looks thrifty."""
    import numpy as np

    with np.errstate(divide="ignore", invalid="ignore"):
        r = per_m[:, 1] / per_m[:, 0]
    return np.where(np.isfinite(per_m).all(axis=1) & (per_m[:, 0] > 0), r, np.inf)


def torque_tests(up_worst, ratio, per_m, start_unloaded: float, n_nudges: int,
                 min_gain: float = 1e-3) -> dict:  # fmt: skip
    """The four tests a nudge must pass in --torque-load mode, each (nudges,) bool; row 0 of the
    inputs is the current genome: every condition's worst trial `up_worst` (rows, conditions)
    up at least as long as row 0's; the ratio (rows,) below row 0's; the loaded torque per metre
    `per_m[:, 1]` below row 0's by > `min_gain` (a fraction); the unloaded one `per_m[:, 0]` at
    most `start_unloaded` (the climb's first genome's)."""
    import numpy as np

    rows = slice(1, 1 + n_nudges)
    return {"up": np.all(up_worst[rows] >= up_worst[0] - 1e-6, axis=1),
            "lower": ratio[rows] < ratio[0],  # an infinite ratio never passes
            "cheaper": per_m[rows, 1] < per_m[0, 1] * (1 - min_gain),
            "capped": per_m[rows, 0] <= start_unloaded * (1 + 1e-6)}  # fmt: skip


def torque_ranked(up_worst, ratio, per_m, start_unloaded: float, n_nudges: int,
                  min_gain: float = 1e-3):  # fmt: skip
    """Indices (into the nudges) of those that pass every one of `torque_tests`, lowest ratio
    first: each kept step carries the load more cheaply, and the ratio is never bought by
    walking unloaded dearer than at the start."""
    import numpy as np

    t = torque_tests(up_worst, ratio, per_m, start_unloaded, n_nudges, min_gain)
    idx = np.flatnonzero(t["up"] & t["lower"] & t["cheaper"] & t["capped"])
    return [int(i) for i in idx[np.argsort(ratio[1 : 1 + n_nudges][idx], kind="stable")]]


def torque_census(up_worst, ratio, per_m, start_unloaded: float, n_nudges: int) -> str:
    """One line on why few nudges may be kept: how many pass each of `torque_tests` in turn."""
    import numpy as np

    t = torque_tests(up_worst, ratio, per_m, start_unloaded, n_nudges)
    up, lower = t["up"], t["up"] & t["lower"]
    cheaper = lower & t["cheaper"]
    best = ratio[1 : 1 + n_nudges][up].min() if up.any() else np.inf
    return (
        f"of {n_nudges} nudges: {up.sum()} stay up, {lower.sum()} of those lower the "
        f"ratio, {cheaper.sum()} also carry cheaper, "
        f"{(cheaper & t['capped']).sum()} also unloaded ≤ the start's; "
        f"lowest ratio of those up {best:.4f}"
    )


def choose_torque(up_worst, ratio, per_m, start_unloaded: float, n_nudges: int,
                  min_gain: float = 1e-3):  # fmt: skip
    """The first of `torque_ranked` (the nudge of lowest ratio that may be kept), or None."""
    ranked = torque_ranked(up_worst, ratio, per_m, start_unloaded, n_nudges, min_gain)
    return ranked[0] if ranked else None


def stacks(current, nudges, ranked, most: int) -> tuple[list, list]:
    """--combine: the first m ≤ `most` nudges of `ranked` applied together, for m = 2, 3, …,
    one gene each (a gene's second nudge in the ranking is skipped): ([picked], [genes])."""
    import numpy as np

    picked, rows, g = [], [], np.array(current)
    for j in ranked:
        i, d = nudges[j]
        if len(picked) == most or any(nudges[q][0] == i for q in picked):
            continue
        g = g.copy()
        g[i] = np.clip(g[i] + d, 0.0, 1.0)
        picked.append(j)
        if len(picked) > 1:
            rows.append(g)
    return picked, rows


def speed_record(mean_v_m_s, row: int, tolerance: float | None) -> dict:
    """climb.json's speed field of one row: each condition's mean actual m/s over its trials;
    {} without --speed-tolerance."""
    if tolerance is None:
        return {}
    return {"mean_velocity_m_s": [float(x) for x in mean_v_m_s[row].mean(axis=1)]}


def torque_record(per_m, row: int) -> dict:
    """climb.json's torque fields of one row of `per_m` (rows, 0 % / P %); {} without it."""
    if per_m is None:
        return {}
    a, b = (float(x) for x in per_m[row])
    return {"torque_ratio": b / a, "torque_per_m_0_pct": a, "torque_per_m_load_pct": b}


def choose(score, speeds, n_nudges: int) -> int | None:
    """Index (into the nudges) of the one to keep, or None: the best score among the nudges
    whose every unloaded speed's worst trial is at least the current genome's (row 0 of `score`
    (rows,) and `speeds` (rows, speeds)), if it beats row 0."""
    import numpy as np

    ok = np.all(speeds[1 : 1 + n_nudges] >= speeds[0] - 1e-6, axis=1)
    cand = np.where(ok, score[1 : 1 + n_nudges], -np.inf)
    if not n_nudges or cand.max() <= score[0] + 1e-6:
        return None
    return int(np.argmax(cand))


def main(argv=None) -> int:
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--genome", required=True, help="genome .npz to start from")
    p.add_argument("--out", required=True, help="output folder (genome.npz, climb.json)")
    p.add_argument("--velocities", type=any_float, nargs="+",
                   default=[-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3],
                   help="unloaded signed push targets that must not get worse, m/s")  # fmt: skip
    p.add_argument(
        "--loads",
        type=positive_float,
        nargs="+",
        default=[150.0, 175.0, 200.0],
        help="torso loads, %% of the body's own mass, walked at --load-velocity",
    )
    p.add_argument(
        "--load-velocity",
        type=positive_float,
        default=0.25,
        help="push target of the loaded walks, m/s (0.25, as load.py)",
    )
    p.add_argument("--seconds", type=positive_float, default=10.0, help="walk length s (10)")
    p.add_argument("--trials", type=positive_int, default=2, help="keys per condition (2)")
    p.add_argument("--seed", type=nonneg_int, default=3, help="PRNG seed of the keys (3)")
    p.add_argument("--nudge", type=positive_float, default=0.05, metavar="D",
                   help="gene step, genes in [0, 1] (0.05)")  # fmt: skip
    p.add_argument("--steps", type=positive_int, default=5, help="most nudges kept (5)")
    p.add_argument("--torque-load", type=positive_float, default=None, metavar="P",
                   help="climb toward a lower torque ratio, P %% against 0 %% load")  # fmt: skip
    p.add_argument("--combine", type=positive_int, default=1, metavar="K",
                   help="with --torque-load: also try the best K nudges together (1)")  # fmt: skip
    p.add_argument("--speed-tolerance", type=positive_float, default=None, metavar="F",
                   help="unloaded walks also score their speed: in full within F·|v| of the "
                        "target v (0.3 is #10's velocity test)")  # fmt: skip
    add_walk_flags(p)
    args = p.parse_args(argv)
    if args.combine > 1 and args.torque_load is None:
        fail(PROG, "argument --combine: needs --torque-load")
    if args.nudge >= 1:
        fail(PROG, f"argument --nudge: must be in (0, 1), got {args.nudge:g}")
    if args.speed_tolerance is not None and args.torque_load is not None:
        fail(PROG, "argument --speed-tolerance: not with --torque-load (it ranks by torque ratio)")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        fail(PROG, f"argument --out: {out} exists and is not a folder")

    import numpy as np

    from tangojax import genome

    try:
        g0, meta = genome.load(args.genome)
        settings = genome.walk_settings(meta, **walk_flags(args))
    except ValueError as e:
        fail(PROG, f"argument --genome: {e}")

    import jax
    import jax.numpy as jnp
    from _common import trial_keys
    from variants import nudge_rows

    from tangojax import sim

    tq = args.torque_load
    v, loads = conditions(args.velocities, args.loads + ([] if tq is None else [0.0, tq]),
                          args.load_velocity)  # fmt: skip
    if tq is not None:  # conditions() files the 0 % walk among the loads: mark it by position
        i0, i1 = len(v) - 2, len(v) - 1
    c, k, n_genes = len(v), args.trials, len(g0)
    n = 2 * n_genes + 1  # fixed batch: a gene at a bound repeats row 0, so nothing recompiles
    run = sim.make_batched_rollout(sim.SimConfig(seconds=args.seconds, **settings))

    def batch(rows_n):  # the same k keys everywhere
        return (jnp.tile(trial_keys(args.seed, k), (rows_n * c, 1)),
                jnp.tile(jnp.repeat(jnp.asarray(v, jnp.float32), k), rows_n),
                jnp.tile(jnp.repeat(jnp.asarray(loads, jnp.float32), k), rows_n))  # fmt: skip

    def scenario(g, key, vel, pct):
        return sim.scenario(g, key, vel, 0.0, 0.0, sim.load_kg(g, pct))

    make = jax.jit(jax.vmap(scenario))

    batches = {}  # rows → inputs: two batch sizes at most (the scan, --combine), two compiles

    def walk(rows):
        genes = jnp.repeat(jnp.asarray(np.stack(rows), jnp.float32), c * k, axis=0)
        b = batches.setdefault(len(rows), batch(len(rows)))
        res, _ = jax.device_get(run(make(genes, *b)))
        return tuple(np.asarray(x).reshape(len(rows), c, k) for x in
                     (res.seconds_walked, res.torque_integral_nms, res.distance_m,
                      res.mean_velocity_m_s))  # fmt: skip

    def torque_of(torque, dist):
        per_m = torque_per_m(torque, dist)[:, [i0, i1]]  # (rows, 0 % / P %)
        return per_m, torque_ratio(per_m)

    names = genome.gene_names()
    log = {"genome": args.genome, "velocities_m_s": v, "loads_pct": loads,
           "seconds": args.seconds, "trials": k, "seed": args.seed, "nudge": args.nudge,
           "torque_load_pct": tq, "speed_tolerance": args.speed_tolerance,
           "command": " ".join(sys.argv), "steps": []}  # fmt: skip
    current = np.asarray(g0, np.float32)
    print(genome.describe(settings))
    print("conditions: " + " ".join(f"{a:+.2f}@{b:g}%" for a, b in zip(v, loads, strict=True)))
    for step in range(args.steps + 1):
        t0 = time.perf_counter()
        nudges, rows = nudge_rows(current, args.nudge)
        rows = [current] + rows + [current] * (n - 1 - len(rows))
        up, torque, dist, mean_v = walk(rows)
        acc = speed_accuracy(mean_v, v, len(args.velocities), args.speed_tolerance)
        score, speeds = scores(up, args.seconds, len(args.velocities), acc)
        per_m, ratio = (None, None) if tq is None else torque_of(torque, dist)
        if step == 0:
            log["start"] = {"score": float(score[0]), "worst_up_s": up[0].min(axis=1).tolist(),
                            **speed_record(mean_v, 0, args.speed_tolerance),
                            **torque_record(per_m, 0)}  # fmt: skip
            start_unloaded = None if tq is None else float(per_m[0, 0])
        extra = "" if tq is None else (f", ratio {ratio[0]:.4f} ({per_m[0, 0]:.1f} → "
                                       f"{per_m[0, 1]:.1f} N·m·s/m)")  # fmt: skip
        if args.speed_tolerance is not None:
            walked = mean_v[0, : len(args.velocities)].mean(axis=1)  # m/s per unloaded push
            extra += ", m/s " + " ".join(f"{x:+.3f}" for x in walked)
        print(f"step {step}: score {score[0]:.4f}{extra}, worst up s "
              f"{' '.join(f'{x:5.2f}' for x in up[0].min(axis=1))} "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)  # fmt: skip
        if step == args.steps:
            break
        if tq is None:
            j = choose(score, speeds, len(nudges))
            ranked = [] if j is None else [j]
        else:
            ranked = torque_ranked(up.min(axis=2), ratio, per_m, start_unloaded, len(nudges))
            print("  " + torque_census(up.min(axis=2), ratio, per_m, start_unloaded, len(nudges)))
        if not ranked:
            print("no nudge " + ("beats" if tq is None else "lowers the ratio of")
                  + " the current genome: stop")  # fmt: skip
            break
        kept, new, r = ranked[:1], rows[1 + ranked[0]], 1 + ranked[0]
        picked, combos = stacks(current, nudges, ranked, args.combine)
        if combos:  # the best m nudges together, m = 2…K: keep the lowest ratio that may be kept
            pad = [current] * (args.combine - 1 - len(combos))
            up2, torque2, dist2, _ = walk([current, *combos, *pad])
            per_m2, ratio2 = torque_of(torque2, dist2)
            best = choose_torque(up2.min(axis=2), ratio2, per_m2, start_unloaded, len(combos), 0)
            print("  together: " + " ".join(f"{m + 2}:{x:.4f}" for m, x in
                                            enumerate(ratio2[1 : 1 + len(combos)])))  # fmt: skip
            if best is not None and ratio2[1 + best] < ratio[r]:
                kept, new = picked[: best + 2], combos[best]
                up, per_m, ratio, r = up2, per_m2, ratio2, 1 + best
                score = scores(up2, args.seconds, 0)[0]
        changes = []
        for j in kept:
            i, d = nudges[j]
            before, after = genome.physical_value(current, i), genome.physical_value(new, i)
            changes.append({"gene": names[i], "index": i, "step": d, "from": before, "to": after})
        current = np.asarray(new, np.float32)
        rec = {"score": float(score[r]), "worst_up_s": up[r].min(axis=1).tolist(),
               **speed_record(mean_v, r, args.speed_tolerance),
               **torque_record(per_m, r)}  # fmt: skip
        log["steps"].append(changes[0] | rec if len(changes) == 1 else {"genes": changes} | rec)
        tail = f", score {score[r]:.4f}" + ("" if tq is None else f", ratio {ratio[r]:.4f}")
        print("  keep " + ", ".join(f"{x['gene']} {x['step']:+.3f}: {x['from']:.4g} -> "
                                    f"{x['to']:.4g}" for x in changes) + tail)  # fmt: skip
        out.mkdir(parents=True, exist_ok=True)
        genome.save(str(out / "genome.npz"), current, **(meta | {"climbed_from": args.genome}))
        tmp = out / ".climb.json.tmp"
        tmp.write_text(json.dumps(log, indent=1))
        tmp.replace(out / "climb.json")
        if tq is None and score[r] >= 1.0 - 1e-6:  # up everywhere: nothing can score higher
            print("every condition's worst trial is up the whole walk: stop")
            break
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
