"""Variants of one genome, changed gene by gene, pushed at several speeds in one batched call.

    python experiments/variants.py --genome handset --set "w_knee[0]=-1" \\
        --set "w_hip_torque=0.5,w_swing_hip[1]=1.5" --velocities 0.1 0.2 0.3 -0.1 -0.2 -0.3 0

Row 0 is the genome as given; each --set is one more row. A --set assigns physical values (the
units of tangojax.controller.GENE_TABLE and tangojax.body.GENE_TABLE) to named genes; an index
picks one entry of a vector field, no index sets them all. The per-neuron fields tau and gain
take the neuron's name, e.g. "gain[AV]=2" (their numeric index counts controller.EVOLVED, which
has no WIN: gain[6] is AV). Prints seconds up, steps, reflex
pulses and seconds with both feet in the air (hops) per push speed, means over --trials keys
(for reading why a genome falls: results/EVOLUTION.md).

    python experiments/variants.py --genome results/champion.npz --nudge 0.08 --velocities -0.3

--nudge D adds, in the same call, every single-gene step of ±D (genes are in [0, 1]) and ranks
them by their worst speed's mean seconds up: which one gene, moved how far, rescues a fall.

    python experiments/variants.py --genome results/champion.npz --nudge 0.08 --velocities 0.25 \\
        --load-pct 150 --seconds 20

--load-pct P puts P % of each variant's own body mass on its torso (as experiments/load.py does):
which gene carries a heavier load.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

try:
    import tangojax  # noqa: F401
except ImportError:  # running from a checkout without `pip install -e .`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tangojax.cli import (  # noqa: E402
    Parser,
    add_load_flag,
    add_walk_flags,
    any_float,
    fail,
    nonneg_int,
    positive_float,
    positive_int,
    walk_flags,
)

PROG = "variants.py"


def nudge_rows(g0, d: float) -> tuple[list, list]:
    """Every single-gene step of -d and +d from g0, clipped to [0, 1]: ([(gene, step)], [genes]).
    A gene already at a bound has the one step that moves it."""
    import numpy as np

    nudges, rows = [], []
    for i in range(len(g0)):
        for step in (-d, d):
            g = np.array(g0)
            g[i] = np.clip(g[i] + step, 0.0, 1.0)
            if g[i] != g0[i]:
                nudges.append((i, step))
                rows.append(g)
    return nudges, rows


def rank_nudges(g0, nudges, rows, up, mass_kg) -> list[dict]:
    """The nudges ranked by their worst speed's seconds up, then by the mean over speeds;
    `up` (nudge, speed). Each: gene name, index, step, physical value from and to, seconds up,
    and the simulated body's mass with its load (`mass_kg`, per nudge)."""
    import numpy as np

    from tangojax import genome

    if not nudges:
        return []
    names = genome.gene_names()
    order = np.lexsort((-up.mean(axis=1), -up.min(axis=1)))  # last key sorts first
    return [{"gene": names[nudges[j][0]], "index": nudges[j][0], "step": nudges[j][1],
             "value": genome.physical_value(rows[j], nudges[j][0]),
             "from": genome.physical_value(g0, nudges[j][0]),
             "seconds_up": up[j].tolist(), "loaded_mass_kg": float(mass_kg[j])}
            for j in order]  # fmt: skip


def main(argv=None) -> int:
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--genome", default="handset", help="genome .npz or 'handset' (default)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME[i]=V,...",
        help="one variant: physical gene values, e.g. 'w_knee[0]=-1,gain[AV]=2' (repeat for "
        "more variants)",
    )
    p.add_argument(
        "--velocities",
        type=any_float,
        nargs="+",
        default=[0.1, 0.2, 0.3, -0.1, -0.2, -0.3, 0.0],
        help="signed push targets m/s",
    )
    p.add_argument("--seconds", type=positive_float, default=10.0, help="walk length s (10)")
    p.add_argument("--seed", type=nonneg_int, default=3, help="PRNG seed (3)")
    p.add_argument(
        "--trials",
        type=positive_int,
        default=1,
        help="walks per variant and speed, each with its own key; means are printed",
    )
    p.add_argument(
        "--nudge",
        type=positive_float,
        default=None,
        metavar="D",
        help="also every single-gene step of +D and -D (genes in [0, 1]), ranked by the worst "
        "speed's seconds up",
    )
    p.add_argument("--top", type=positive_int, default=15, help="ranked nudges to print (15)")
    add_load_flag(p)
    add_walk_flags(p)
    p.add_argument("--json", action="store_true", help="last line: one JSON object")
    args = p.parse_args(argv)  # fmt: skip
    if args.nudge is not None and args.nudge >= 1:
        fail(PROG, f"argument --nudge: must be in (0, 1), got {args.nudge:g}")

    import numpy as np

    from tangojax import genome

    try:
        g0, meta = genome.load(args.genome)
        settings = genome.walk_settings(meta, **walk_flags(args))
    except ValueError as e:
        fail(PROG, f"argument --genome: {e}")
    rows = [np.asarray(g0, np.float32)]
    for text in args.set:
        try:
            rows.append(genome.apply_set(g0, text))
        except ValueError as e:
            fail(PROG, f"argument --set: {e}")
    labels = ["(as given)"] + args.set
    nudges, nudged = nudge_rows(rows[0], args.nudge) if args.nudge else ([], [])
    rows += nudged

    import jax
    import jax.numpy as jnp

    from tangojax import sim

    n, s, k = len(rows), len(args.velocities), args.trials
    run = sim.make_batched_rollout(sim.SimConfig(seconds=args.seconds, **settings))
    genes = jnp.repeat(jnp.asarray(np.stack(rows)), s * k, axis=0)  # (variant, speed, trial)
    v = jnp.tile(jnp.repeat(jnp.asarray(args.velocities, jnp.float32), k), n)
    keys = jax.random.split(jax.random.PRNGKey(args.seed), n * s * k)
    load_kg = jax.vmap(sim.load_kg, (0, None))(genes, args.load_pct)  # each variant's own body
    scenarios = jax.vmap(sim.scenario, in_axes=(0, 0, 0, None, None, 0))
    res, _ = jax.device_get(run(scenarios(genes, keys, v, 0.0, 0.0, load_kg)))
    up = res.seconds_walked.reshape(n, s, k).mean(axis=2)
    steps = (res.steps_forward + res.steps_backward).reshape(n, s, k).mean(axis=2)
    fires = res.reflex_fires.sum(axis=-1).reshape(n, s, k).mean(axis=2)
    in_air = res.flight_s.reshape(n, s, k).mean(axis=2)
    loaded_kg = res.body_mass_kg.reshape(n, s * k).mean(axis=1)  # as simulated, load included
    print(genome.describe(settings))
    if args.load_pct:
        print(
            f"torso load {args.load_pct:g} % of the body mass ({float(load_kg[0]):.1f} kg as given)"
        )
    print("push m/s: " + " ".join(f"{x:+.2f}" for x in args.velocities))
    report = []
    for i, label in enumerate(labels):
        print(f"{label}\n  up s   {' '.join(f'{x:5.2f}' for x in up[i])}\n"
              f"  steps  {' '.join(f'{x:5.1f}' for x in steps[i])}\n"
              f"  pulses {' '.join(f'{x:5.1f}' for x in fires[i])}\n"
              f"  flight {' '.join(f'{x:5.2f}' for x in in_air[i])}")  # fmt: skip
        report.append({"set": label, "seconds_up": up[i].tolist(), "steps": steps[i].tolist(),
                       "reflex_pulses": fires[i].tolist(),
                       "flight_s": in_air[i].tolist(),
                       "loaded_mass_kg": float(loaded_kg[i])})  # fmt: skip
    m = len(labels)
    ranked = rank_nudges(rows[0], nudges, rows[m:], up[m:], loaded_kg[m:])
    if ranked:
        print(f"single-gene nudges of ±{args.nudge:g}, best {min(args.top, len(ranked))} of "
              f"{len(ranked)} by the worst speed (as given: {up[0].min():.2f} s)")  # fmt: skip
        for r in ranked[: args.top]:
            print(f"  {r['gene']:22s} {r['step']:+6.3f}  {r['from']:8.4g} -> {r['value']:<8.4g} "
                  f"up s {' '.join(f'{x:5.2f}' for x in r['seconds_up'])}")  # fmt: skip
    if args.json:
        print(
            json.dumps(
                {
                    "genome": args.genome,
                    "velocities": args.velocities,
                    "seconds": args.seconds,
                    "seed": args.seed,
                    "load_pct": args.load_pct,
                    **dataclasses.asdict(settings["wiring"]),
                    "max_flight_s": settings["max_flight_s"],
                    "push_point": settings["push_point"],
                    "push_max_n": settings["push_max_n"],
                    "variants": report,
                    "nudge": args.nudge,
                    "nudges": ranked,
                }
            )
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
