"""Greedy single-gene search from one genome: after evolution, climb toward heavier loads while
keeping the push speeds (results/EVOLUTION.md, session 13).

    python experiments/climb.py --genome results/probes/g265_ankle150_gainAV.npz \\
        --loads 150 175 200 --out runs/climb --steps 8

Each step walks the genome and every single-gene nudge of ±D (experiments/variants.py's
`nudge_rows`) in one batched call, on these conditions: the unloaded pushes of --velocities
(default ±0.1, ±0.2, ±0.3 m/s and 0) and a forward push of --load-velocity with each of
--loads % of the body's own mass on its torso (as experiments/load.py). A walk scores the
fraction of --seconds it stays up; a variant scores the mean over conditions of its worst trial
(higher is better). The best nudge is kept if it beats the current genome's score and makes no
unloaded speed's worst trial shorter; else the search stops. --seed picks the trial keys: keep it
apart from the test scripts' (velocity.py, load.py: seed 0) so the tests stay unseen.

Writes to --out after every kept step (atomically): genome.npz (the current genome, its walk
settings recorded as tango.py records them) and climb.json (every step: gene, from → to, score,
seconds up per condition). It stops after --steps kept steps, when no nudge beats the genome,
or when the genome's worst trial is up the whole walk in every condition (score 1).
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


def scores(up_s, seconds: float, n_speeds: int):
    """(variants,) mean over conditions of the worst trial's fraction up, and (variants, speeds)
    the unloaded speeds' worst trial in s; `up_s` (variant, condition, trial)."""
    worst = up_s.min(axis=2)
    return (worst / seconds).mean(axis=1), worst[:, :n_speeds]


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
    add_walk_flags(p)
    args = p.parse_args(argv)
    if args.nudge >= 1:
        fail(PROG, f"argument --nudge: must be in (0, 1), got {args.nudge:g}")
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

    v, loads = conditions(args.velocities, args.loads, args.load_velocity)
    c, k, n_genes = len(v), args.trials, len(g0)
    n = 2 * n_genes + 1  # fixed batch: a gene at a bound repeats row 0, so nothing recompiles
    run = sim.make_batched_rollout(sim.SimConfig(seconds=args.seconds, **settings))
    keys = jnp.tile(trial_keys(args.seed, k), (n * c, 1))  # the same k keys everywhere
    v_b = jnp.tile(jnp.repeat(jnp.asarray(v, jnp.float32), k), n)
    pct_b = jnp.tile(jnp.repeat(jnp.asarray(loads, jnp.float32), k), n)

    def scenario(g, key, vel, pct):
        return sim.scenario(g, key, vel, 0.0, 0.0, sim.load_kg(g, pct))

    make = jax.jit(jax.vmap(scenario))

    def walk(rows):
        genes = jnp.repeat(jnp.asarray(np.stack(rows), jnp.float32), c * k, axis=0)
        res, _ = jax.device_get(run(make(genes, keys, v_b, pct_b)))
        return np.asarray(res.seconds_walked).reshape(n, c, k)

    names = genome.gene_names()
    log = {"genome": args.genome, "velocities_m_s": v, "loads_pct": loads,
           "seconds": args.seconds, "trials": k, "seed": args.seed, "nudge": args.nudge,
           "command": " ".join(sys.argv), "steps": []}  # fmt: skip
    current = np.asarray(g0, np.float32)
    print(genome.describe(settings))
    print("conditions: " + " ".join(f"{a:+.2f}@{b:g}%" for a, b in zip(v, loads, strict=True)))
    for step in range(args.steps + 1):
        t0 = time.perf_counter()
        nudges, rows = nudge_rows(current, args.nudge)
        rows = [current] + rows + [current] * (n - 1 - len(rows))
        up = walk(rows)
        score, speeds = scores(up, args.seconds, len(args.velocities))
        if step == 0:
            log["start"] = {"score": float(score[0]), "worst_up_s": up[0].min(axis=1).tolist()}
        print(f"step {step}: score {score[0]:.4f}, worst up s "
              f"{' '.join(f'{x:5.2f}' for x in up[0].min(axis=1))} "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)  # fmt: skip
        if step == args.steps:
            break
        j = choose(score, speeds, len(nudges))
        if j is None:
            print("no nudge beats the current genome: stop")
            break
        i, d = nudges[j]
        before, after = genome.physical_value(current, i), genome.physical_value(rows[1 + j], i)
        current = np.asarray(rows[1 + j], np.float32)
        log["steps"].append({"gene": names[i], "index": i, "step": d, "from": before,
                             "to": after, "score": float(score[1 + j]),
                             "worst_up_s": up[1 + j].min(axis=1).tolist()})  # fmt: skip
        print(f"  keep {names[i]} {d:+.3f}: {before:.4g} -> {after:.4g}, score {score[1 + j]:.4f}")
        out.mkdir(parents=True, exist_ok=True)
        genome.save(str(out / "genome.npz"), current, **(meta | {"climbed_from": args.genome}))
        tmp = out / ".climb.json.tmp"
        tmp.write_text(json.dumps(log, indent=1))
        tmp.replace(out / "climb.json")
        if score[1 + j] >= 1.0 - 1e-6:  # up the whole time everywhere: no nudge can score higher
            print("every condition's worst trial is up the whole walk: stop")
            break
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
