"""Test-drive one genome: push it at a signed velocity and report how it walks.

python experiments/walk.py --genome results/champion.npz --velocity 0.2 --seconds 20
python experiments/walk.py --genome handset --velocity -0.1 --seconds 5 --json
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time

from tangojax.cli import (
    Parser,
    add_load_flag,
    add_walk_flags,
    any_float,
    fail,
    nonneg_float,
    nonneg_int,
    positive_float,
    walk_flags,
)


def parse(argv):
    p = Parser(prog="walk.py", description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--genome",
        required=True,
        help="genome .npz (with a 'genes' array, e.g. champion.npz) or 'handset'",
    )
    p.add_argument(
        "--velocity",
        type=any_float,
        required=True,
        help="signed push target in m/s (negative = pushed backward)",
    )
    p.add_argument("--seconds", type=positive_float, default=20.0, help="walk length in s")
    p.add_argument("--seed", type=nonneg_int, default=0, help="PRNG seed (noise, Ω)")
    p.add_argument(
        "--noise",
        type=nonneg_float,
        default=0.0,
        help="e of equations (3) and (4) as a fraction (0.1 = 10 %%)",
    )
    add_load_flag(p)
    p.add_argument(
        "--push",
        choices=("one-sided", "two-sided"),
        default="one-sided",
        help="one-sided (default): the push never pulls; two-sided: the I-P force may also brake "
        "(the default before 2026-12-14, which evolution exploited; results/EVOLUTION.md)",
    )
    add_walk_flags(p)
    p.add_argument("--json", action="store_true", help="last line: one JSON object")
    return p.parse_args(argv)  # fmt: skip


def walk(genes, velocity, seconds, seed=0, noise=0.0, load_pct=0.0, one_sided=True, settings=None):
    """Run one pushed walk (`settings`: `genome.walk_settings(...)`, default the paper's wiring
    and no hop limit); returns a dict of its numbers."""
    import jax

    from tangojax import body, fitness, genome, sim

    settings = genome.walk_settings({}) if settings is None else settings
    load_kg = float(sim.load_kg(genes, load_pct))
    cfg = sim.SimConfig(seconds=seconds, push_one_sided=one_sided, **settings)
    sc = sim.scenario(genes, jax.random.PRNGKey(seed), velocity, noise, noise, load_kg, seconds)
    run = jax.jit(lambda s: sim.rollout(body.base_model(), s, cfg)[0])
    r = jax.device_get(run(sc))
    return {
        "velocity_target": velocity,
        "seconds": seconds,
        "steps": int(r.steps_forward + r.steps_backward),
        "steps_forward": int(r.steps_forward),
        "steps_backward": int(r.steps_backward),
        "fell": bool(r.fell or r.diverged),
        "diverged": bool(r.diverged),
        "seconds_walked": float(r.seconds_walked),
        "distance_m": float(r.distance_m),
        "mean_velocity": float(r.mean_velocity_m_s),
        "torque_integral": float(r.torque_integral_nms),
        "mechanical_work_j": float(r.mechanical_work_j),
        "mean_torque": float(r.mean_torque_nm),
        "mean_push_force": float(r.mean_push_force_n),
        "mean_abs_pitch": float(r.mean_abs_pitch_rad),
        # x with --pitch-reference push: from the lean that cancels the push's moment
        "mean_abs_pitch_from_push_lean": float(r.mean_abs_pitch_from_push_lean_rad),
        "mean_abs_hip_acc_z": float(r.mean_abs_hip_acc_z_m_s2),
        "load_kg": load_kg,
        "noise": noise,
        "fitness": float(fitness.fitness_from_result(r)),
        # equation (2) in body units: fitness = t / ((1 + p)(1 + z)(1 + x)(1 + f))
        "fitness_terms": dict(zip("tpzxf", map(float, fitness.fitness_terms(r)), strict=True)),
        "reflex_fires": [int(v) for v in r.reflex_fires],  # left, right network
        "flight_s": float(r.flight_s),  # both feet in the air: a hop, not a walk
        "max_flight_s": settings["max_flight_s"],
        "push_point": settings["push_point"],
        "push_max_n": settings["push_max_n"],
        "wiring": dataclasses.asdict(settings["wiring"]),
    }


def main(argv=None):
    args = parse(sys.argv[1:] if argv is None else argv)
    from tangojax import genome

    try:
        genes, meta = genome.load(args.genome)
    except ValueError as exc:
        fail("walk.py", f"--genome: {exc}")
    try:
        settings = genome.walk_settings(meta, **walk_flags(args))
    except ValueError as exc:
        fail("walk.py", f"--genome: its recorded walk settings are invalid: {exc}")
    t0 = time.time()
    one_sided = args.push == "one-sided"
    out = walk(genes, args.velocity, args.seconds, args.seed, args.noise, args.load_pct, one_sided,
               settings)  # fmt: skip
    wall = time.time() - t0
    state = "FELL" if out["fell"] else "stayed up"
    src = meta.get("source", "file")
    print(
        f"genome {args.genome} ({src}), pushed at {args.velocity:+.2f} m/s "
        f"for {args.seconds:g} s ({args.push} push), noise {100 * args.noise:g} %, "
        f"load {args.load_pct:g} %, {genome.describe(settings)}"
    )
    print(
        f"  {state} after {out['seconds_walked']:.2f} s; walked {out['distance_m']:+.2f} m at "
        f"{out['mean_velocity']:+.3f} m/s; steps {out['steps_forward']} forward, "
        f"{out['steps_backward']} backward; both feet in the air {out['flight_s']:.2f} s"
    )
    print(f"  mean torque {out['mean_torque']:.1f} N·m, torque integral "
          f"{out['torque_integral']:.0f} N·m·s, work {out['mechanical_work_j']:.0f} J, "
          f"mean push {out['mean_push_force']:.1f} N, fitness {out['fitness']:.4g}  "
          f"({wall:.1f} s incl. compile)")  # fmt: skip
    ft = out["fitness_terms"]
    print(f"  eq. (2) terms (body units): t {ft['t']:.2f} s, p {ft['p']:.3f}, z {ft['z']:.3f}, "
          f"x {ft['x']:.3f} rad (from the push-cancelling lean "
          f"{out['mean_abs_pitch_from_push_lean']:.3f}), f {ft['f']:.3f}; reflex pulses L "
          f"{out['reflex_fires'][0]}, R {out['reflex_fires'][1]}")  # fmt: skip
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
