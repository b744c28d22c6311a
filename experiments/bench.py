"""Benchmark tangojax on this machine: MJX physics ceiling, full evaluation, one paper-scale GA
generation, native-MuJoCo CPU baseline, memory; writes --out (JSON) and the same stem .md.

    python experiments/bench.py --out runs/bench/bench.json                    # GPU defaults
    python experiments/bench.py --out /tmp/b.json --sizes 4 --steps 20 --episode-seconds 0.1 \\
        --cpu-rollouts 4 --cpu-steps 20 --generations 1 --trials 1 --fast-compile   # smoke test

Every speed is measured in this run, after an ahead-of-time compile (jit(...).lower().compile())
whose trace and compile times are reported separately; results are block_until_ready'd. A native
subset (--cpu-rollouts × --cpu-steps) is extrapolated linearly to the full generation and says so.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
try:
    import tangojax  # noqa: F401
except ImportError:  # running from a checkout without `pip install -e .`
    sys.path.insert(0, str(HERE.parent))
if str(HERE) not in sys.path:  # _native_controller, also for spawned worker processes
    sys.path.insert(0, str(HERE))

from tangojax.cli import (  # noqa: E402
    Parser,
    fail,
    git_commit,
    nonneg_int,
    positive_float,
    positive_int,
)

PROG = "bench.py"
SECTIONS = ("physics", "evaluation", "generation", "native")
CPU_METHODS = ("rollout", "threads", "processes")
OOM_MARKERS = ("RESOURCE_EXHAUSTED", "out of memory", "Out of memory", "OOM")


def _choices(allowed):
    def parse(text):
        items = [t.strip() for t in text.split(",") if t.strip()]
        bad = [t for t in items if t not in allowed]
        if not items or bad:
            raise argparse.ArgumentTypeError(
                f"{text!r}: use a comma-separated subset of {','.join(allowed)}"
            )
        return tuple(dict.fromkeys(items))

    return parse


def parse(argv):
    from tangojax import body, fitness

    ev = fitness.EvalConfig()
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    a = p.add_argument
    a("--out", type=Path, required=True, help="JSON output path (must end in .json); the Markdown "
      "table goes next to it with the suffix .md")  # fmt: skip
    a("--sections", type=_choices(SECTIONS), default=SECTIONS,
      help=f"comma-separated sections to run (default {','.join(SECTIONS)}); skipped ones are "
      "null in the JSON")  # fmt: skip
    a(
        "--sizes",
        type=positive_int,
        nargs="+",
        default=[2048, 8192, 32768],
        help="rollouts per batch for the physics and evaluation sections (default 2048 8192 32768)",
    )
    a(
        "--steps",
        type=positive_int,
        default=1000,
        help="physics steps per rollout in those sections (default 1000 = 5 s)",
    )
    a("--repeats", type=positive_int, default=3, help="timed runs per measurement (default 3)")
    a(
        "--warmup",
        type=nonneg_int,
        default=1,
        help="untimed runs after compiling, before timing (default 1)",
    )
    a(
        "--iterations",
        type=positive_int,
        default=body.SOLVER_ITERATIONS,
        help=f"solver iterations on the model, MJX and native (default {body.SOLVER_ITERATIONS})",
    )
    a(
        "--ls-iterations",
        type=positive_int,
        default=body.LS_ITERATIONS,
        help=f"solver line-search iterations (default {body.LS_ITERATIONS})",
    )
    a(
        "--unroll",
        type=positive_int,
        default=1,
        help="lax.scan unroll of the physics-only loop (default 1; sim.rollout's scan is fixed)",
    )
    a("--seed", type=nonneg_int, default=0, help="PRNG seed for bodies, genomes, speeds")
    a("--islands", type=positive_int, default=2, help="GA islands (default 2, the paper's)")
    a("--pop", type=positive_int, default=50, help="individuals per island (default 50)")
    a(
        "--trials",
        type=positive_int,
        default=ev.trials,
        help=f"forward/backward push pairs per individual (default {ev.trials}: 20 walks)",
    )
    a(
        "--episode-seconds",
        type=positive_float,
        default=ev.episode_seconds,
        help=f"simulated seconds per walk (default {ev.episode_seconds}, fitness.EvalConfig's)",
    )
    a(
        "--generations",
        type=positive_int,
        default=3,
        help="timed GA generations, mean reported (default 3)",
    )
    a(
        "--project-generations",
        type=positive_int,
        default=800,
        help="project a run of this many generations (default 800, the paper's)",
    )
    a("--cpu-rollouts", type=positive_int, default=None,
      help="native baseline: rollouts actually run (default: all of the generation's); the "
      "wall time is scaled linearly to the generation's rollouts")  # fmt: skip
    a("--cpu-steps", type=positive_int, default=None,
      help="native baseline: physics steps actually run (default: the whole episode); scaled "
      "linearly to the episode")  # fmt: skip
    a(
        "--cpu-threads",
        type=positive_int,
        default=None,
        help="native threads/processes (default: the CPU cores this process may use)",
    )
    a("--cpu-methods", type=_choices(CPU_METHODS), default=CPU_METHODS,
      help="native ways to step, fastest one compared: rollout (mujoco.rollout nstep=1 per "
      "step), threads (mj_step, a thread per chunk), processes (mj_step, a spawned process per "
      f"chunk); default {','.join(CPU_METHODS)}")  # fmt: skip
    a("--cpu-early-exit", choices=("off", "on", "both"), default="both",
      help="native: also (on/both) run with each walk stopped once it falls, as a CPU user "
      "would; the JAX comparison uses the lockstep (off) rows unless only 'on' ran (default "
      "both)")  # fmt: skip
    a("--find-max", action="store_true",
      help="double the evaluation batch from 2 × max(--sizes) until out of memory (GPU; on CPU "
      "only --max-rollouts stops it)")  # fmt: skip
    a(
        "--max-rollouts",
        type=positive_int,
        default=2**21,
        help="largest batch --find-max tries (default 2097152)",
    )
    a(
        "--find-max-steps",
        type=positive_int,
        default=10,
        help="steps per rollout in --find-max runs (memory does not grow with steps; default 10)",
    )
    a("--cpu-devices", type=positive_int, default=None, metavar="N",
      help="on a CPU: N XLA CPU devices (jax_num_cpu_devices), the generation's walks split "
      "over them as tango.py --cpu-devices does (default: JAX's one)")  # fmt: skip
    a("--fast-compile", action="store_true",
      help="set jax_disable_most_optimizations: faster XLA compiles for smoke tests; run "
      "times are then NOT representative")  # fmt: skip
    args = p.parse_args(argv)
    _validate(args, body.TIMESTEP_S)
    return args


def _validate(args, dt: float) -> None:
    if args.out.suffix != ".json":
        fail(PROG, f"argument --out: {str(args.out)!r} must end in .json")
    if args.out.exists() and args.out.is_dir():
        fail(PROG, f"argument --out: {str(args.out)!r} is a directory")
    args.episode_steps = int(round(args.episode_seconds / dt))
    if args.episode_steps < 1:
        fail(PROG, f"argument --episode-seconds: must be ≥ one {dt} s step")
    args.gen_rollouts = args.islands * args.pop * args.trials * 2
    if args.cpu_rollouts is None:
        args.cpu_rollouts = args.gen_rollouts
    elif args.cpu_rollouts > args.gen_rollouts:
        fail(PROG, f"argument --cpu-rollouts: {args.cpu_rollouts} exceeds the generation's "
             f"{args.gen_rollouts} rollouts")  # fmt: skip
    if args.cpu_steps is None:
        args.cpu_steps = args.episode_steps
    elif args.cpu_steps > args.episode_steps:
        fail(PROG, f"argument --cpu-steps: {args.cpu_steps} exceeds the episode's "
             f"{args.episode_steps} steps")  # fmt: skip
    if args.cpu_threads is None:
        args.cpu_threads = _cores()
    if args.find_max and args.max_rollouts <= max(args.sizes):
        fail(PROG, f"argument --max-rollouts: must exceed max(--sizes) = {max(args.sizes)}")
    args.sizes = sorted(set(args.sizes))  # ascending: the process-wide peak grows with them


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _log(msg: str) -> None:
    print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


# --- Measuring ------------------------------------------------------------------------------


def _aot(jitted, *args):
    """(compiled, trace s, compile s) of a jitted function for these arguments."""
    t0 = time.perf_counter()
    lowered = jitted.lower(*args)
    t1 = time.perf_counter()
    compiled = lowered.compile()
    return compiled, t1 - t0, time.perf_counter() - t1


def _timed(fn, args, repeats: int, warmup: int) -> list[float]:
    import jax

    for _ in range(warmup):
        jax.block_until_ready(fn(*args))
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        out.append(time.perf_counter() - t0)
    return out


def _peak_bytes():
    """Process-wide peak device bytes ('peak_bytes_in_use'), None where not reported (CPU)."""
    import jax

    try:
        stats = jax.devices()[0].memory_stats()
    except Exception:  # noqa: BLE001
        return None
    return None if not stats else stats.get("peak_bytes_in_use")


def _compiled_bytes(compiled):
    """XLA's static memory estimate of one compiled program (bytes), None if unavailable."""
    try:
        ma = compiled.memory_analysis()
    except Exception:  # noqa: BLE001
        return None
    if isinstance(ma, (list, tuple)):
        ma = ma[0] if ma else None
    if ma is None:
        return None
    fields = ("argument", "output", "temp", "alias", "generated_code")
    out = {f: getattr(ma, f"{f}_size_in_bytes", None) for f in fields}
    known = [out[f] for f in ("argument", "output", "temp") if out[f] is not None]
    out["total"] = sum(known) - (out["alias"] or 0) if known else None
    return out


def _stats(times: list[float]) -> dict:
    return {"run_s": times, "run_s_mean": statistics.fmean(times), "run_s_min": min(times)}


# --- JAX programs -----------------------------------------------------------------------------


def make_physics(base, steps: int, unroll: int):
    """jit: keys (B,) → final qpos (B, 9) after `steps` zero-torque steps of random bodies."""
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    from tangojax import body, physics

    def one(key):
        m = body.apply(base, body.sample(key))
        d = mjx.forward(m, mjx.make_data(m))
        zero = jnp.zeros(6, jnp.float32)  # zero cap: the servo gives no torque, no damping

        def f(d, _):
            return physics.step(m, d, zero, zero)[0], None

        d, _ = jax.lax.scan(f, d, None, length=steps, unroll=unroll)
        return d.qpos

    return jax.jit(jax.vmap(one))


def random_scenarios(key, n: int):
    """n scenarios: random genomes, ±U[0.1, 0.3] m/s pushes alternating, no noise or load."""
    import jax
    import jax.numpy as jnp

    from tangojax import sim

    kg, kk, ks = jax.random.split(key, 3)
    f32 = jnp.float32
    sign = jnp.where(jnp.arange(n) % 2 == 0, 1.0, -1.0)
    return sim.Scenario(
        genes=jax.random.uniform(kg, (n, sim.NUM_GENES), f32),
        key=jax.random.split(kk, n),
        target_velocity_m_s=(sign * jax.random.uniform(ks, (n,), f32, 0.1, 0.3)).astype(f32),
        internal_noise=jnp.zeros(n, f32),
        external_noise=jnp.zeros(n, f32),
        load_kg=jnp.zeros(n, f32),
        duration_s=jnp.full(n, jnp.inf, f32),
    )


def raw_key_fitness(fitness_fn):
    """fitness_fn accepting a typed PRNG key (ga passes one) by handing it the raw key data.

    trials.scenarios reshapes `split(key)` as if it were raw uint32 pairs.
    """
    import jax
    import jax.numpy as jnp

    def fn(key, genomes):
        if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
            key = jax.random.key_data(key)
        return fitness_fn(key, genomes)

    return fn


# --- Sections ---------------------------------------------------------------------------------


def run_physics(args, base) -> dict:
    import jax

    rows = []
    for n in args.sizes:
        _log(f"physics: {n} rollouts × {args.steps} steps")
        keys = jax.random.split(jax.random.PRNGKey(args.seed), n)
        compiled, trace_s, compile_s = _aot(make_physics(base, args.steps, args.unroll), keys)
        times = _timed(compiled, (keys,), args.repeats, args.warmup)
        row = {"rollouts": n, "steps": args.steps, "trace_s": trace_s, "compile_s": compile_s,
               **_stats(times)}  # fmt: skip
        row["steps_per_s"] = n * args.steps / row["run_s_mean"]
        row["peak_bytes_in_use"] = _peak_bytes()
        row["compiled_bytes"] = _compiled_bytes(compiled)
        rows.append(row)
        del compiled
    return {
        "what": "vmap over random bodies (body.sample → body.apply) of lax.scan(physics.step) with "
        "zero torque caps (no actuation, no servo damping), from mjx.forward of the rest pose",
        "unroll": args.unroll,
        "rows": rows,
    }


def _evaluation_program(args, base, n: int, steps: int):
    import jax

    from tangojax import body, sim

    cfg = sim.SimConfig(seconds=steps * body.TIMESTEP_S, early_exit=False)  # lock-step
    assert cfg.n_steps == steps
    sc = random_scenarios(jax.random.PRNGKey(args.seed + 1), n)
    return sim.make_batched_rollout(cfg, base), sc


def run_evaluation(args, base, physics) -> dict:
    rows = []
    ceiling = {r["rollouts"]: r["steps_per_s"] for r in (physics or {}).get("rows", [])}
    for n in args.sizes:
        _log(f"evaluation: {n} rollouts × {args.steps} steps")
        run, sc = _evaluation_program(args, base, n, args.steps)
        compiled, trace_s, compile_s = _aot(run, sc)
        times = _timed(compiled, (sc,), args.repeats, args.warmup)
        row = {"rollouts": n, "steps": args.steps, "trace_s": trace_s, "compile_s": compile_s,
               **_stats(times)}  # fmt: skip
        row["steps_per_s"] = n * args.steps / row["run_s_mean"]
        row["ratio_to_physics"] = (row["steps_per_s"] / ceiling[n]) if n in ceiling else None
        row["peak_bytes_in_use"] = _peak_bytes()
        row["compiled_bytes"] = _compiled_bytes(compiled)
        rows.append(row)
        del compiled, sc
    return {
        "what": "jit(vmap(sim.rollout)) via sim.make_batched_rollout: body.apply, controller, push "
        "PI, physics.step, step detection and fitness sums, random genomes, ±0.1–0.3 m/s pushes",
        "rows": rows,
    }


def _ga_setup(args, base):
    import jax

    from tangojax import fitness, ga

    gcfg = ga.GAConfig(islands=args.islands, pop=args.pop)
    ecfg = fitness.EvalConfig(
        trials=args.trials, episode_seconds=args.episode_seconds, early_exit=False
    )  # lock-step, as the native baseline
    state = ga.init(jax.random.PRNGKey(args.seed), gcfg, fitness.NUM_GENES)
    return gcfg, ecfg, state


def run_generation(args, base) -> dict:
    import jax

    from tangojax import fitness, ga

    gcfg, ecfg, state = _ga_setup(args, base)
    mesh = None
    if (args.cpu_devices or 1) > 1 and jax.default_backend() == "cpu":
        from tangojax import shard

        mesh = shard.make_mesh(args.cpu_devices)
        state = shard.put_replicated(state, mesh)  # the GA state whole on every device
    devices = 1 if mesh is None else mesh.size
    _log(f"generation: {args.islands}×{args.pop}, {args.gen_rollouts} walks of "
         f"{args.episode_steps} steps on {devices} device(s)")  # fmt: skip
    fit = raw_key_fitness(fitness.make_fitness_fn(ecfg, base, mesh))
    # on a mesh the outputs are pinned replicated, as tangojax.evolve does, so the state goes round
    pinned = None if mesh is None else shard.replicated(mesh)
    step = jax.jit(ga.make_step(gcfg, fit, jit=False), out_shardings=pinned)
    compiled, trace_s, compile_s = _aot(step, state)
    for _ in range(args.warmup):
        state, _ = jax.block_until_ready(compiled(state))
    times, best = [], []
    for _ in range(args.generations):
        t0 = time.perf_counter()
        state, metrics = jax.block_until_ready(compiled(state))
        times.append(time.perf_counter() - t0)
        best.append(float(metrics.best_fitness))
    mean = statistics.fmean(times)
    steps = args.gen_rollouts * args.episode_steps
    return {
        "what": "ga.make_step(GAConfig(islands, pop), fitness.make_fitness_fn(EvalConfig(trials, "
        "episode_seconds))): evaluation of every individual + selection/breeding, one program",
        "islands": args.islands,
        "pop": args.pop,
        "trials": args.trials,
        "walks_per_individual": 2 * args.trials,
        "rollouts": args.gen_rollouts,
        "episode_seconds": args.episode_seconds,
        "episode_steps": args.episode_steps,
        "devices": devices,
        "trace_s": trace_s,
        "compile_s": compile_s,
        "generation_s": times,
        "generation_s_mean": mean,
        "generation_s_min": min(times),
        "steps_per_s": steps / mean,
        "best_fitness": best,
        "project_generations": args.project_generations,
        "projected_run_s": mean * args.project_generations,
        "projected_run_h": mean * args.project_generations / 3600.0,
        "peak_bytes_in_use": _peak_bytes(),
        "compiled_bytes": _compiled_bytes(compiled),
    }


def controller_agreement(k: dict, n: int = 64, seed: int = 0) -> dict:
    """Max |numpy port − controller.step| over n random parameters, states and sensors."""
    import _native_controller as nat
    import jax
    import jax.numpy as jnp
    import numpy as np

    from tangojax import controller, ctrnn, physics

    ks = jax.random.split(jax.random.PRNGKey(seed), 9)
    params = jax.vmap(controller.from_genes)(jax.random.uniform(ks[0], (n, controller.NUM_GENES)))
    y = 2.0 * jax.random.normal(ks[1], (n, 2, controller.N_PER_LEG))
    charge = 2.0 * jax.random.uniform(ks[2], (n, 2))
    keys = jax.random.split(ks[3], n)
    sensors = physics.Sensors(
        pitch_rad=0.3 * jax.random.normal(ks[4], (n,)),
        pitch_rate_rad_s=jax.random.normal(ks[5], (n,)),
        joint_angle_rad=0.5 * jax.random.normal(ks[6], (n, 2, 3)),
        joint_vel_rad_s=2.0 * jax.random.normal(ks[7], (n, 2, 3)),
        foot_force_n=400.0 * jax.random.uniform(ks[8], (n, 2)),
        torso_vel_x_m_s=jnp.full((n,), 0.2),
        hip_height_m=jnp.ones(n),
        hip_acc_z_m_s2=jnp.zeros(n),
    )
    state = controller.ControllerState(y=y, charge_s=charge, key=keys)
    new, cmd = jax.jit(jax.vmap(controller.step))(params, state, sensors)
    # controller.step draws Ω from split(state.key)[1]; draw the same numbers for the port
    noise = jax.vmap(lambda kk: ctrnn.draw_noise(jax.random.split(kk)[1], (2, 12)))(keys)
    f64 = lambda a: np.asarray(a, np.float64)  # noqa: E731
    p = {f: f64(getattr(params, f)) for f in params.__dataclass_fields__}
    sens = dict(pitch=f64(sensors.pitch_rad), rate=f64(sensors.pitch_rate_rad_s),
                vx=f64(sensors.torso_vel_x_m_s), q=f64(sensors.joint_angle_rad),
                qd=f64(sensors.joint_vel_rad_s), ff=f64(sensors.foot_force_n))  # fmt: skip
    y2, c2, v2, t2 = nat.controller_step(k, p, f64(y), f64(charge), sens, f64(noise))
    diff = {
        "y": float(np.max(np.abs(y2 - f64(new.y)))),
        "charge_s": float(np.max(np.abs(c2 - f64(new.charge_s)))),
        "v_desired_rad_s": float(np.max(np.abs(v2 - f64(cmd.v_desired_rad_s).reshape(n, 6)))),
        "max_torque_nm": float(np.max(np.abs(t2 - f64(cmd.max_torque_nm).reshape(n, 6)))),
    }
    diff["max"] = max(diff.values())
    diff["samples"] = n
    return diff


def _native_inputs(args, base):
    """Subset of the generation-0 rollouts: (xmls, body_index, ctrl params, scenario dict)."""
    import jax
    import numpy as np

    from tangojax import body, controller, fitness, sim, trials

    gcfg, ecfg, state = _ga_setup(args, base)
    genomes = np.asarray(state.genomes).reshape(-1, fitness.NUM_GENES)
    sc = trials.scenarios(jax.random.PRNGKey(args.seed + 2), genomes, ecfg)
    per = 2 * args.trials  # walks per individual
    idx = np.arange(args.cpu_rollouts) * (args.gen_rollouts // args.cpu_rollouts)
    genome_of = idx // per
    uniq, body_index = np.unique(genome_of, return_inverse=True)
    xmls = [body.to_mjcf(body.from_genes(genomes[g, : body.NUM_GENES])) for g in uniq]
    genes = np.asarray(sc.genes)[idx]
    params = jax.vmap(controller.from_genes)(genes[:, body.NUM_GENES :])
    p = {f: np.asarray(getattr(params, f), np.float64) for f in params.__dataclass_fields__}
    bp = jax.vmap(body.from_genes)(genes[:, : body.NUM_GENES])
    s = sim.SimConfig()
    scen = {
        "target_velocity_m_s": np.asarray(sc.target_velocity_m_s, np.float64)[idx],
        "weight_n": np.asarray(bp.total_mass_kg(), np.float64) * sim.GRAVITY_M_S2,
        "stand_h_m": np.asarray(bp.standing_hip_height_m(), np.float64),
        "base_damping": np.asarray(body.base_mj_model().dof_damping[3:9], np.float64),
        "push_kp_n_s_m": s.push_kp_n_s_m,
        "push_ki_n_m": s.push_ki_n_m,
        "push_max_n": s.push_max_n,
        "push_one_sided": s.push_one_sided,
        "fall_height_fraction": s.fall_height_fraction,
        "fall_pitch_rad": s.fall_pitch_rad,
    }
    return xmls, np.asarray(body_index), p, scen


def run_native(args, base) -> dict:
    import _native_controller as nat
    import mujoco
    import numpy as np

    k = nat.constants()
    agreement = controller_agreement(k, seed=args.seed)
    t0 = time.perf_counter()
    xmls, body_index, p, sc = _native_inputs(args, base)
    inputs_s = time.perf_counter() - t0
    n, steps, threads = args.cpu_rollouts, args.cpu_steps, args.cpu_threads
    scale = (args.gen_rollouts / n) * (args.episode_steps / steps)
    it, ls = args.iterations, args.ls_iterations
    modes = {"off": (False,), "on": (True,), "both": (False, True)}[args.cpu_early_exit]
    rows = []
    for early in modes:
        for method in args.cpu_methods:
            _log(f"native {method}{' early-exit' if early else ''}: {n} rollouts × {steps} "
                 f"steps, {threads} threads")  # fmt: skip
            out, wall, setup = _native_run(method, xmls, body_index, k, p, sc, args, early)
            rows.append({
                "method": method,
                "early_exit": early,
                "threads": min(threads, n),
                "rollouts": n,
                "steps": steps,
                "setup_s": setup,
                "wall_s": wall,
                "simulated_steps": int(np.sum(out["stepped"])),
                "steps_per_s": int(np.sum(out["stepped"])) / wall,
                "projected_generation_s": wall * scale,
                "mean_fitness": float(np.mean(out["fitness"])),
                "mean_seconds_walked": float(np.mean(out["seconds_walked"])),
                "fraction_fell": float(np.mean(out["fell"] | out["diverged"])),
            })  # fmt: skip
    lockstep = [r for r in rows if not r["early_exit"]] or rows
    best = min(lockstep, key=lambda r: r["wall_s"])
    early_rows = [r for r in rows if r["early_exit"]]
    best_early = min(early_rows, key=lambda r: r["wall_s"]) if early_rows else None
    note = (f"wall time of {n} rollouts × {steps} steps scaled linearly by {scale:.6g} to "
            f"{args.gen_rollouts} rollouts × {args.episode_steps} steps" if scale != 1.0
            else "the whole generation was run natively")  # fmt: skip
    if early_rows:
        note += ("; early-exit times depend on when walks fall (generation 0 is random, so it "
                 "falls early: the CPU's best case)")  # fmt: skip
        if steps < args.episode_steps:
            note += ", and scaling them over steps is only an upper bound"
    return {
        "what": nat.DESCRIPTION,
        "controller_max_abs_diff": agreement,
        "solver": {"iterations": it, "ls_iterations": ls},
        "mujoco_version": mujoco.__version__,
        "cores": threads,
        "rollouts_measured": n,
        "steps_measured": steps,
        "generation_rollouts": args.gen_rollouts,
        "episode_steps": args.episode_steps,
        "extrapolated": scale != 1.0,
        "extrapolation_factor": scale,
        "note": note,
        "inputs_s": inputs_s,
        "rows": rows,
        "best_method": best["method"],
        "best_early_exit": best["early_exit"],
        "projected_generation_s": best["projected_generation_s"],
        "projected_run_h": best["projected_generation_s"] * args.project_generations / 3600.0,
        "early_exit_best_method": best_early["method"] if best_early else None,
        "early_exit_projected_generation_s": (
            best_early["projected_generation_s"] if best_early else None
        ),
    }


def _native_run(method, xmls, body_index, k, p, sc, args, early):
    """(totals, loop wall s, setup s) of one native method on fresh models."""
    import _native_controller as nat

    it, ls, steps, threads = args.iterations, args.ls_iterations, args.cpu_steps, args.cpu_threads
    if method == "processes":
        return nat.run_processes(xmls, body_index, it, ls, k, p, sc, steps, threads, args.seed,
                                 early)  # fmt: skip
    t0 = time.perf_counter()
    models = nat.build_models(xmls, body_index, it, ls)
    build = time.perf_counter() - t0
    runner = nat.run_rollout if method == "rollout" else nat.run_threads
    out, wall, setup = runner(models, k, p, sc, steps, threads, args.seed, early)
    return out, wall, setup + build


def find_max(args, base) -> dict:
    """Double the evaluation batch until the device runs out of memory (or --max-rollouts)."""
    import gc

    import jax

    n, ok, tried = 2 * max(args.sizes), None, []
    failed, error = None, None
    while n <= args.max_rollouts:
        _log(f"find-max: {n} rollouts × {args.find_max_steps} steps")
        try:
            run, sc = _evaluation_program(args, base, n, args.find_max_steps)
            compiled, _, _ = _aot(run, sc)
            jax.block_until_ready(compiled(sc))
            tried.append({"rollouts": n, "ok": True, "peak_bytes_in_use": _peak_bytes(),
                          "compiled_bytes": _compiled_bytes(compiled)})  # fmt: skip
            ok = n
            del compiled, sc
        except Exception as e:  # noqa: BLE001  (XlaRuntimeError and friends)
            msg = str(e).strip().splitlines()[0][:300] if str(e).strip() else type(e).__name__
            tried.append({"rollouts": n, "ok": False, "error": msg})
            failed, error = n, msg
            if not any(m in str(e) for m in OOM_MARKERS):
                error = f"not an out-of-memory error: {msg}"
            break
        finally:
            gc.collect()
        n *= 2
    return {"largest_ok": ok, "first_failed": failed, "error": error,
            "steps": args.find_max_steps, "cap": args.max_rollouts, "tried": tried}  # fmt: skip


# --- Report -----------------------------------------------------------------------------------


def _version(mod: str):
    from importlib import metadata

    try:
        return metadata.version(mod)
    except metadata.PackageNotFoundError:
        return None


def _config(name: str):
    import jax

    try:
        return jax.config.read(name)
    except Exception:  # noqa: BLE001  (older/newer JAX)
        return getattr(jax.config, name, None)


def environment(args, base) -> dict:
    import jax
    import mujoco

    from tangojax import body

    dev = jax.devices()[0]
    env = {k: v for k, v in os.environ.items()
           if k.startswith(("XLA_", "JAX_", "TF_GPU", "CUDA_VISIBLE"))}  # fmt: skip
    return {
        "started_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "argv": sys.argv[1:] if args.argv is None else list(args.argv),
        "git_commit": git_commit(HERE),
        "platform": dev.platform,
        "device_kind": dev.device_kind,
        "device_count": jax.device_count(),
        "host": platform.node(),
        "cpu": platform.processor() or platform.machine(),
        "cpu_cores": _cores(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "jaxlib": _version("jaxlib"),
        "mujoco": mujoco.__version__,
        "mujoco_mjx": _version("mujoco-mjx"),
        "numpy": _version("numpy"),
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
        "env": env,
        "fast_compile": args.fast_compile,
        "x64": bool(_config("jax_enable_x64")),
        "timestep_s": body.TIMESTEP_S,
        "solver": {
            "iterations": int(base.opt.iterations),
            "ls_iterations": int(base.opt.ls_iterations),
            "library_default_iterations": body.SOLVER_ITERATIONS,
            "library_default_ls_iterations": body.LS_ITERATIONS,
        },  # fmt: skip
    }


def _num(v, fmt="{:.3g}"):
    if v is None:
        return "–"
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return fmt.format(v)


def _mib(v):
    return "–" if v is None else f"{v / 2**20:.1f}"


def markdown(rep: dict) -> str:
    e = rep["environment"]
    lines = [
        f"# tangojax benchmark — {e['device_kind']} ({e['platform']})",
        "",
        f"{e['started_utc']}, jax {e['jax']}, mujoco {e['mujoco']}, mjx {e['mujoco_mjx']}, "
        f"python {e['python']}, {e['cpu_cores']} CPU cores, commit {e['git_commit']}. "
        f"Solver iterations {e['solver']['iterations']}, ls {e['solver']['ls_iterations']}, "
        f"dt {e['timestep_s']} s. XLA_FLAGS `{e['xla_flags'] or '(none)'}`."
        + (" **--fast-compile: run times not representative.**" if e["fast_compile"] else ""),
        "",
    ]
    for key, title in (("physics", "Physics only (zero torque)"),
                       ("evaluation", "Full evaluation (sim.rollout)")):  # fmt: skip
        sec = rep[key]
        if sec is None:
            continue
        lines += [f"## {title}", "", sec["what"] + ".", "",
                  "| rollouts | steps | compile s | run s (mean) | steps/s | × physics | peak MiB "
                  "| program MiB |", "|---:|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
        for r in sec["rows"]:
            cb = (r["compiled_bytes"] or {}).get("total")
            lines.append(
                f"| {r['rollouts']} | {r['steps']} | {_num(r['trace_s'] + r['compile_s'])} | "
                f"{_num(r['run_s_mean'])} | {_num(r['steps_per_s'], '{:.4g}')} | "
                f"{_num(r.get('ratio_to_physics'), '{:.2f}')} | {_mib(r['peak_bytes_in_use'])} | "
                f"{_mib(cb)} |"
            )
        lines.append("")
    g = rep["generation"]
    if g is not None:
        lines += [
            "## One GA generation", "",
            f"{g['islands']} islands × {g['pop']}, {g['walks_per_individual']} walks each = "
            f"{g['rollouts']} rollouts × {g['episode_steps']} steps ({g['episode_seconds']} s) "
            f"on {g.get('devices', 1)} device(s).",
            "",
            "| compile s | generation s (mean) | min | steps/s | "
            f"{g['project_generations']} generations | peak MiB |",
            "|---:|---:|---:|---:|---:|---:|",
            f"| {_num(g['trace_s'] + g['compile_s'])} | {_num(g['generation_s_mean'])} | "
            f"{_num(g['generation_s_min'])} | {_num(g['steps_per_s'], '{:.4g}')} | "
            f"{_num(g['projected_run_h'])} h | {_mib(g['peak_bytes_in_use'])} |",
            "",
        ]  # fmt: skip
    nat = rep["native"]
    if nat is not None:
        lines += [
            "## Native MuJoCo on the CPU (same generation)", "",
            f"{nat['what']}. Controller port vs controller.step: max |Δ| = "
            f"{nat['controller_max_abs_diff']['max']:.2g}. {nat['note'][:1].upper()}"
            f"{nat['note'][1:]}. Steps/s counts the physics steps actually taken.", "",
            "| method | early exit | threads | rollouts × steps | wall s | steps/s | generation s "
            "(projected) | mean fitness | fell |", "|---|---|---:|---:|---:|---:|---:|---:|---:|",
        ]  # fmt: skip
        for r in nat["rows"]:
            lines.append(
                f"| {r['method']} | {'yes' if r['early_exit'] else 'no'} | {r['threads']} | "
                f"{r['rollouts']} × {r['steps']} | "
                f"{_num(r['wall_s'])} | {_num(r['steps_per_s'], '{:.4g}')} | "
                f"{_num(r['projected_generation_s'])} | {_num(r['mean_fitness'])} | "
                f"{_num(r['fraction_fell'], '{:.0%}')} |"
            )
        lines.append("")
    c = rep["comparison"]
    if c is not None:

        def versus(x):
            if not x:
                return "–"
            return f"JAX {x:.3g}× faster" if x >= 1 else f"native {1 / x:.3g}× faster"

        kind = "early exit" if c["native_early_exit"] else "lockstep"
        lines += ["## JAX vs native", "",
                  f"One generation: JAX {_num(c['jax_generation_s'])} s; native "
                  f"({c['native_method']}, {kind}) {_num(c['native_generation_s'])} s"
                  f"{' (extrapolated)' if c['native_extrapolated'] else ''}: "
                  f"**{versus(c['speedup'])}**."]  # fmt: skip
        if c["speedup_vs_early_exit"] is not None and not c["native_early_exit"]:
            lines[-1] += (f" Against native with early exit (walks stop when they fall): "
                          f"{versus(c['speedup_vs_early_exit'])}.")  # fmt: skip
        lines.append("")
    fm = rep["find_max"]
    if fm is not None:
        end = (f"first failure {fm['first_failed']} rollouts: {fm['error']}"
               if fm["first_failed"] else f"no failure up to the cap of {fm['cap']}")  # fmt: skip
        lines += ["## Largest batch", "",
                  f"Largest evaluation batch that ran ({fm['steps']} steps): "
                  f"{fm['largest_ok']} rollouts; {end}.", ""]  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> int:
    args = parse(argv)
    args.argv = argv
    try:  # before any work: a bad --out must not cost a whole benchmark
        args.out.parent.mkdir(parents=True, exist_ok=True)
        if not os.access(args.out.parent, os.W_OK):
            raise PermissionError("not writable")
    except OSError as e:
        fail(PROG, f"argument --out: cannot write to {str(args.out.parent)!r} ({e})")
    import jax

    if args.cpu_devices is not None:
        from tangojax import shard

        try:  # before any JAX operation starts the backends
            shard.set_cpu_devices(args.cpu_devices)
        except ValueError as e:
            fail(PROG, f"argument --cpu-devices: {e}")
    if args.fast_compile:
        try:
            jax.config.update("jax_disable_most_optimizations", True)
        except Exception as e:  # noqa: BLE001
            fail(PROG, f"argument --fast-compile: this JAX refuses it ({e})")
    from tangojax import body

    base = body.base_model()
    base = base.replace(opt=base.opt.replace(iterations=args.iterations,
                                             ls_iterations=args.ls_iterations))  # fmt: skip
    rep = {"schema": 1, "environment": environment(args, base)}
    _log(f"{rep['environment']['device_kind']}, jax {jax.__version__}, sections "
         f"{','.join(args.sections)}")  # fmt: skip
    t0 = time.perf_counter()
    s = args.sections
    rep["physics"] = run_physics(args, base) if "physics" in s else None
    rep["evaluation"] = run_evaluation(args, base, rep["physics"]) if "evaluation" in s else None
    rep["generation"] = run_generation(args, base) if "generation" in s else None
    rep["native"] = run_native(args, base) if "native" in s else None
    g, n = rep["generation"], rep["native"]
    rep["comparison"] = None if g is None or n is None else {
        "jax_generation_s": g["generation_s_mean"],
        "native_generation_s": n["projected_generation_s"],
        "native_method": n["best_method"],
        "native_early_exit": n["best_early_exit"],
        "native_extrapolated": n["extrapolated"],
        "speedup": n["projected_generation_s"] / g["generation_s_mean"],
        "speedup_vs_early_exit": (
            None if n["early_exit_projected_generation_s"] is None
            else n["early_exit_projected_generation_s"] / g["generation_s_mean"]
        ),
        "what": "native CPU generation time (fastest method, projected) / JAX generation time "
        "(evaluation + GA), both measured in this run on this machine; speedup_vs_early_exit "
        "uses the native rows that stop a walk when it falls",
    }  # fmt: skip
    rep["find_max"] = find_max(args, base) if args.find_max else None
    rep["total_s"] = time.perf_counter() - t0
    args.out.write_text(json.dumps(rep, indent=2) + "\n")
    md = args.out.with_suffix(".md")
    md.write_text(markdown(rep) + "\n")
    _log(f"wrote {args.out} and {md} ({rep['total_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
