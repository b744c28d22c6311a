"""Print one pushed walk as a table: pose, foot loads, winner, stepping pulses, COM, push.

    python experiments/walk_trace.py --genome handset --velocity 0.2 --seconds 3

A row every --every seconds until the fall. Columns: time s, hip x m, torso pitch rad, hip and
knee angles of each leg (rad; hip + = thigh forward, knee + = flexed), foot forces N, tanh of
the winner neurons (+1 = stance), FWD and BWD pulse neuron states, tanh of the COM neurons, the
push force N, and the applied knee and ankle torques N·m of each leg (a motor caps at 100 N·m
per unit activation, controller.T_SCALE_NM; the ankle's at --ankle-torque-nm). For reading why
a genome falls (results/EVOLUTION.md).

    python experiments/walk_trace.py --genome results/champion.npz --velocity 0.25 --load-pct 130

--load-pct P puts P % of the body's own mass on the torso, as experiments/load.py does.
"""

from __future__ import annotations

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
    fail,
    positive_float,
    walk_flags,
)

PROG = "walk_trace.py"
HEADER = ("   t      x  pitch  hipL  knL  hipR  knR |  F_L  F_R | winL winR |"
          "  fwdL  fwdR  bwdL  bwdR | comL comR |  push |  tkL  tkR  taL  taR")  # fmt: skip


def main(argv=None) -> int:
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--genome", required=True, help="genome .npz or 'handset'")
    p.add_argument("--velocity", type=float, required=True, help="signed push target (m/s)")
    p.add_argument("--seconds", type=positive_float, default=3.0, help="walk length s (3)")
    p.add_argument("--every", type=positive_float, default=0.1, help="s between rows (0.1)")
    p.add_argument("--seed", type=int, default=11, help="PRNG seed (11)")
    p.add_argument("--push", choices=("one-sided", "two-sided"), default="one-sided",
                   help="push law (walk.py --push)")  # fmt: skip
    p.add_argument("--set", metavar="NAME[i]=V,...", default=None,
                   help="change genes first, physical values (as variants.py --set)")  # fmt: skip
    add_load_flag(p)
    add_walk_flags(p)
    args = p.parse_args(argv)
    import jax
    import numpy as np

    from tangojax import body, genome, sim
    from tangojax import controller as C

    try:
        genes, meta = genome.load(args.genome)
        settings = genome.walk_settings(meta, **walk_flags(args))
    except ValueError as e:
        fail(PROG, f"argument --genome: {e}")
    if args.set:
        try:
            genes = genome.apply_set(genes, args.set)
        except ValueError as e:
            fail(PROG, f"argument --set: {e}")
    cfg = sim.SimConfig(seconds=args.seconds, record_every=1,
                        push_one_sided=args.push == "one-sided", **settings)  # fmt: skip
    load_kg = float(sim.load_kg(genes, args.load_pct))
    sc = sim.scenario(genes, jax.random.PRNGKey(args.seed), args.velocity, load_kg=load_kg)
    res, tr = jax.device_get(jax.jit(lambda s: sim.rollout(body.base_model(), s, cfg))(sc))
    q, y, ff, tau = tr.qpos, tr.neurons, tr.foot_force_n, tr.torque_nm  # tau: hip/knee/ankle L, R
    if args.load_pct:
        print(f"torso load {args.load_pct:g} % of the body mass ({load_kg:.1f} kg)")
    every = max(1, round(args.every / body.TIMESTEP_S))
    print(HEADER)
    for i in range(every - 1, len(q), every):
        print(f"{tr.time_s[i]:4.2f} {q[i, 0]:6.2f} {q[i, 2]:6.2f} {q[i, 3]:5.2f} {q[i, 4]:4.2f} "
              f"{q[i, 6]:5.2f} {q[i, 7]:4.2f} | {ff[i, 0]:4.0f} {ff[i, 1]:4.0f} | "
              f"{np.tanh(y[i, 0, C.WIN]):4.1f} {np.tanh(y[i, 1, C.WIN]):4.1f} | "
              f"{y[i, 0, C.FWD]:5.2f} {y[i, 1, C.FWD]:5.2f} {y[i, 0, C.BWD]:5.2f} "
              f"{y[i, 1, C.BWD]:5.2f} | {np.tanh(y[i, 0, C.COM]):4.2f} "
              f"{np.tanh(y[i, 1, C.COM]):4.2f} | {tr.push_force_n[i]:5.1f} | {tau[i, 1]:4.0f} "
              f"{tau[i, 4]:4.0f} {tau[i, 2]:4.0f} {tau[i, 5]:4.0f}")  # fmt: skip
        if not tr.alive[i]:
            break
    state = f"fell after {float(res.seconds_walked):.2f} s" if res.fell else "stayed up"
    peak = np.abs(y[:, :, [C.FWD, C.BWD]]).max(axis=0)  # (leg, FWD/BWD) over every step
    print(f"{state}; reflex pulses L {int(res.reflex_fires[0])}, R {int(res.reflex_fires[1])}; "
          f"peak |FWD| L {peak[0, 0]:.2f} R {peak[1, 0]:.2f}, |BWD| L {peak[0, 1]:.2f} "
          f"R {peak[1, 1]:.2f}; steps {int(res.steps_forward)} forward, "
          f"{int(res.steps_backward)} backward")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
