"""One pushed walk as a single `lax.scan` over physics steps (§5.1, §5.2, §5.3).

`rollout(base_model, scenario, cfg)` simulates one genome in one scenario; callers flatten every
(individual × trial × direction) into ONE vmap axis over this function, so a whole population is a
single jitted call. Body parameters enter the model per rollout through `body.apply` inside that
vmap. Nothing is early-exited: a fallen or diverged walk keeps its slot and is masked out, which
keeps every rollout in lock-step on the GPU.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct
from mujoco import mjx

from tangojax import body, controller, limits, physics

NUM_GENES = body.NUM_GENES + controller.NUM_GENES  # genome = body genes ++ controller genes

GRAVITY_M_S2 = 9.81
TOUCHDOWN_FRACTION = 0.1  # foot loaded above this fraction of body weight = in contact
LIFTOFF_FRACTION = 0.02  # hysteresis: below this fraction the foot is in the air
MIN_AIR_S = 0.08  # a touchdown counts as a step only after this long in the air
MIN_STEP_M = 0.02  # landing foot must be this far ahead of (behind) the other foot


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Static rollout settings (hashable; changing them recompiles)."""

    seconds: float = 10.0  # episode length; a scenario may stop earlier via `duration_s`
    # I-P force controller on torso velocity: F = Ki·∫(v_target − v) dt − Kp·v. Proportional on
    # the measurement (not the error) gives a step-free, overshoot-free push (ζ ≈ 1 at 42 kg).
    push_kp_n_s_m: float = 400.0
    push_ki_n_m: float = 900.0
    # saturation of the push force, N; the integral is clamped likewise
    push_max_n: float = limits.PUSH_MAX_DEFAULT_N
    # A push cannot pull: F·sign(v_target) ≥ 0 (and no force at all for a 0 m/s target). A
    # two-sided force also brakes a forward fall; evolution learned to lean on it (EVOLUTION.md).
    push_one_sided: bool = True
    fall_height_fraction: float = 0.6  # fallen when the hip is below this × standing height
    fall_pitch_rad: float = 1.0  # … or the torso pitches further than this
    # … or both feet stay in the air longer than this (s): walking keeps a foot on the ground, so
    # a hop ends the walk like a fall (inf = off, the default). EVOLUTION.md: evolution hopped.
    max_flight_s: float = float("inf")
    record_every: int = 0  # >0: also return a trace sampled every this many steps
    noise: bool = True  # False compiles the noise terms out (e = 0 must give the same walk)
    # Stop simulating once the walk has fallen (a `lax.while_loop`; under vmap it runs until the
    # whole batch is done). Same Result as running on, except that a divergence after the fall no
    # longer counts. False keeps the lock-step scan (benchmarks, traces always scan).
    early_exit: bool = True
    # where the push acts on the torso body (PUSH_POINTS): "com", its centre of mass, which a load
    # moves up, or "hip", the waist, where the push exerts no moment about the hips (session 33)
    push_point: str = "com"
    wiring: controller.Wiring = controller.PAPER  # static knee-wiring variant (controller.Wiring)

    @property
    def n_steps(self) -> int:
        return int(round(self.seconds / body.TIMESTEP_S))


@struct.dataclass
class Scenario:
    """Per-rollout inputs; every field may carry a leading batch axis under vmap."""

    genes: jax.Array  # (NUM_GENES,) in [0, 1]
    key: jax.Array  # PRNG key (noise draws and the controller's Ω)
    target_velocity_m_s: jax.Array  # () signed desired torso velocity; − = pushed backward
    internal_noise: jax.Array  # () e of equation (3) as a fraction (0.1 = 10 %)
    external_noise: jax.Array  # () e of equation (4) as a fraction
    load_kg: jax.Array  # () extra torso mass (§5.3)
    duration_s: jax.Array  # () stop accumulating after this (≤ SimConfig.seconds)


def body_mass_kg(genes) -> jax.Array:
    """Unloaded total mass (kg) of the body that a genome (NUM_GENES,) describes; vmappable."""
    return body.from_genes(jnp.asarray(genes)[: body.NUM_GENES]).total_mass_kg()


def load_kg(genes, load_pct) -> jax.Array:
    """§5.3's extra torso load (kg): `load_pct` % of the genome's own unloaded body mass."""
    return body_mass_kg(genes) * (jnp.asarray(load_pct, jnp.float32) / 100.0)


def scenario(genes, key, target_velocity_m_s, internal_noise=0.0, external_noise=0.0,
             load_kg=0.0, duration_s=jnp.inf) -> Scenario:  # fmt: skip
    """A Scenario with float32 leaves (so batches never mix weak types)."""
    f = lambda x: jnp.asarray(x, jnp.float32)  # noqa: E731
    return Scenario(f(genes), key, f(target_velocity_m_s), f(internal_noise), f(external_noise),
                    f(load_kg), f(duration_s))  # fmt: skip


@struct.dataclass
class Result:
    """Per-rollout totals (means are over the time walked)."""

    seconds_walked: jax.Array  # t of equation (2): time before falling (s)
    fell: jax.Array  # bool
    diverged: jax.Array  # bool: NaN/inf appeared in the state
    mean_torque_nm: jax.Array  # p: mean Σ|τ| over the six joints
    mean_abs_hip_acc_z_m_s2: jax.Array  # z: mean |vertical hip acceleration|
    mean_abs_pitch_rad: jax.Array  # x: mean |torso pitch| ("rotation of the hip")
    # x measured from the lean that cancels the push's moment about the hip (push_lean_rad):
    # mean |pitch − that lean| (rad), fitness.EvalConfig.pitch_reference "push" (session 35)
    mean_abs_pitch_from_push_lean_rad: jax.Array
    mean_push_force_n: jax.Array  # f: mean |push force|
    torque_integral_nms: jax.Array  # ∫ Σ|τ| dt
    torque_by_joint_nms: jax.Array  # (6,) ∫ |τ| dt of hip, knee, ankle left, then right
    # ∫ Σ cap dt: the maximum torque the network made available to its six motors (Fig. 2's
    # second actuator input, ODE's fmax), whether or not the servo used it (physics.step)
    torque_cap_integral_nms: jax.Array
    mean_torque_cap_nm: jax.Array  # the same cap's mean Σ over the time walked (p, "cap")
    mechanical_work_j: jax.Array  # ∫ Σ|τ·ω| dt
    steps_forward: jax.Array  # touchdowns of the leading foot ahead of the other
    steps_backward: jax.Array  # touchdowns behind the other
    distance_m: jax.Array  # signed hip displacement while walking
    mean_velocity_m_s: jax.Array  # distance / seconds walked
    body_mass_kg: jax.Array  # total mass of this (noisy, loaded) body
    load_kg: jax.Array  # the extra torso mass of it that is load (§5.3), 0 unloaded
    hip_height_m: jax.Array  # its standing hip height
    reflex_fires: jax.Array  # (2,) stepping-reflex pulses (k) of the left, right network
    flight_s: jax.Array  # time walked with both feet in the air (hopping, not walking) (s)


@struct.dataclass
class Trace:
    """Sampled every `record_every` steps: axis 0 is time."""

    time_s: jax.Array
    qpos: jax.Array  # (T, 9)
    foot_force_n: jax.Array  # (T, 2)
    torso_vel_m_s: jax.Array  # (T,)
    push_force_n: jax.Array  # (T,)
    torque_nm: jax.Array  # (T, 6)
    torque_cap_nm: jax.Array  # (T, 6) the motors' maximum torque (≥ |τ| but at impacts)
    alive: jax.Array  # (T,) bool
    neurons: jax.Array  # (T, 2, N_PER_LEG) controller states y (leg L/R, controller.WIN … STR)


@struct.dataclass
class FootState:
    """Step detector of both feet (axis 0: left, right)."""

    in_air: jax.Array  # (2,) bool, with hysteresis between LIFTOFF and TOUCHDOWN loads
    air_s: jax.Array  # (2,) time since liftoff (s)
    steps: jax.Array  # (2,) counted forward, backward steps


def detect_steps(fs: FootState, foot_force_n, foot_x_m, weight_n, count) -> FootState:
    """Count a step at each touchdown that follows ≥ MIN_AIR_S in the air; forward when the landing
    foot is ahead of the other by MIN_STEP_M, backward when behind. `count` (0/1) masks the step."""
    in_air = jnp.where(fs.in_air, foot_force_n < TOUCHDOWN_FRACTION * weight_n,
                       foot_force_n < LIFTOFF_FRACTION * weight_n)  # fmt: skip
    touchdown = fs.in_air & ~in_air & (fs.air_s >= MIN_AIR_S)
    lead = foot_x_m - foot_x_m[::-1]
    fwd = (touchdown & (lead > MIN_STEP_M)).sum()
    bwd = (touchdown & (lead < -MIN_STEP_M)).sum()
    steps = fs.steps + count * jnp.stack([fwd, bwd]).astype(jnp.float32)
    air_s = jnp.where(in_air, fs.air_s + body.TIMESTEP_S, 0.0)
    return FootState(in_air, air_s, steps)


@struct.dataclass
class _Carry:
    data: mjx.Data
    sensors: physics.Sensors  # read from `data` once per step, reused by the next step's controller
    ctrl_state: controller.ControllerState
    push_integral: jax.Array  # ∫(v_target − v) dt (m)
    alive: jax.Array
    diverged: jax.Array
    t_walked: jax.Array
    sums: jax.Array  # (15,) Σ torque, Σ|acc z|, Σ|pitch|, Σ|F|, Σ|τ·ω|, count, Σ both feet up,
    # then Σ|τ| of each of the six joints, Σ of the six torque caps, Σ|pitch − push lean|
    feet: FootState
    x_start: jax.Array  # hip x at t = 0 (m)
    x_last: jax.Array  # hip x at the last walked step (m)
    fires: jax.Array  # (2,) reflex pulses so far (a pulse resets its leg's recharge counter)
    flight_run_s: jax.Array  # how long both feet have been in the air without a break (s)


def push_bounds(target_velocity_m_s, one_sided: bool):
    """(lo, hi) of the push force and its integral, in units of their limits: (−1, 1) two-sided;
    one-sided (0, 1) forward, (−1, 0) backward, (0, 0) for a 0 m/s target (a push never pulls).
    experiments/_native_controller.py mirrors this in numpy."""
    if not one_sided:
        return -1.0, 1.0
    side = jnp.sign(target_velocity_m_s)
    return jnp.minimum(side, 0.0), jnp.maximum(side, 0.0)


def make_body(base_model: mjx.Model, sc: Scenario, key: jax.Array, noise: bool = True):
    """(model, params, actuator scale (6,)): genes → body, eq. (3) noise, torso load."""
    kb, ka = jax.random.split(key)
    params = body.from_genes(sc.genes[: body.NUM_GENES])
    act_scale = jnp.ones(6, jnp.float32)
    if noise:
        params = body.perturb(kb, params, sc.internal_noise)
        # eq. (3): ae = (1 − rand)·e, read as "the actuator loses up to e of its strength"
        act_scale = 1.0 - (1.0 - jax.random.uniform(ka, (6,))) * sc.internal_noise
    params = params.replace(torso_load_kg=sc.load_kg)
    return body.apply(base_model, params), params, act_scale


PUSH_POINTS = limits.PUSH_POINTS


def push_xfrc(xpos, xipos, push_n, push_point: str = "com"):
    """`xfrc_applied` (nbody, 6) of a horizontal push of push_n N on the torso body, at its centre
    of mass ("com") or at the hip ("hip", the body's frame origin), from the bodies' world frame
    origins xpos and COMs xipos (nbody, 3). xfrc_applied acts at the COM, so a force elsewhere adds
    the couple (point − COM) × F, whose y part for F along x is (point − COM)_z · F."""
    limits.check_push_point(push_point)
    xfrc = jnp.zeros((xpos.shape[0], 6)).at[body.TORSO, 0].set(push_n)
    if push_point == "hip":
        r_z = xpos[body.TORSO, 2] - xipos[body.TORSO, 2]
        xfrc = xfrc.at[body.TORSO, 4].set(r_z * push_n)
    return xfrc


def push_lean_rad(push_n, torso_kg, push_point: str = "com"):
    """The torso pitch (rad, + forward) at which gravity cancels the push's moment about the hip:
    m g z_c sin θ + F z_c cos θ = 0, so tan θ = −F / (m g) with m the torso body's mass, load
    included; 0 for a push at the hip, which has no moment about it. A pushed walk that leans
    so needs no static hip torque (results/probes/torso_lean.py, session 34)."""
    limits.check_push_point(push_point)
    if push_point == "hip":
        return jnp.zeros_like(push_n)
    return jnp.arctan2(-push_n, torso_kg * GRAVITY_M_S2)


def rollout(base_model: mjx.Model, sc: Scenario, cfg: SimConfig):
    """Simulate one scenario; returns `Result` (and a `Trace` if cfg.record_every > 0)."""
    k_body, k_ctrl, k_run = jax.random.split(sc.key, 3)
    m, params, act_scale = make_body(base_model, sc, k_body, cfg.noise)
    ctrl_params = controller.from_genes(sc.genes[body.NUM_GENES :])
    weight_n = params.total_mass_kg() * GRAVITY_M_S2
    stand_h = params.standing_hip_height_m()
    dt = body.TIMESTEP_S
    d0 = mjx.forward(m, mjx.make_data(m))
    zero = jnp.zeros((), jnp.float32)
    feet0 = FootState(jnp.zeros(2, bool), jnp.zeros(2), jnp.zeros(2))
    carry0 = _Carry(d0, physics.read_sensors(m, d0), controller.init_state(k_ctrl), zero,
                    jnp.bool_(True), jnp.bool_(False), zero, jnp.zeros(15), feet0,
                    d0.qpos[0], d0.qpos[0], jnp.zeros(2), zero)  # fmt: skip

    def step(c: _Carry, i):
        d = c.data
        k = jax.random.fold_in(k_run, i)
        k_act, k_ext = jax.random.split(k)
        ctrl_state, cmd = controller.step(ctrl_params, c.ctrl_state, c.sensors, cfg.wiring)
        v_des = cmd.v_desired_rad_s.reshape(6) * act_scale
        t_max = cmd.max_torque_nm.reshape(6) * act_scale
        if cfg.noise:  # eq. (3) per-step actuator noise in [−e/10, e/10]
            e10 = sc.internal_noise / 10.0
            ka1, ka2 = jax.random.split(k_act)
            v_des = v_des + jax.random.uniform(ka1, (6,), minval=-e10, maxval=e10)
            t_max = t_max + jax.random.uniform(ka2, (6,), minval=-e10, maxval=e10)
        t_max = jnp.abs(t_max)
        # I-P force controller on torso velocity (§5.1 "just enough force")
        err = sc.target_velocity_m_s - d.qvel[0]
        lim = 2.0 * cfg.push_max_n / max(cfg.push_ki_n_m, 1e-9)
        lo, hi = push_bounds(sc.target_velocity_m_s, cfg.push_one_sided)  # × the limit
        integral = jnp.clip(c.push_integral + err * dt, lo * lim, hi * lim)
        push = jnp.clip(cfg.push_ki_n_m * integral - cfg.push_kp_n_s_m * d.qvel[0],
                        lo * cfg.push_max_n, hi * cfg.push_max_n)  # fmt: skip
        # eq. (4) external noise, e read in percent: (rand − 0.5)·0.5·(100 e) N along x and z
        xfrc = push_xfrc(d.xpos, d.xipos, push, cfg.push_point)
        lean = push_lean_rad(push, m.body_mass[body.TORSO], cfg.push_point)
        if cfg.noise:
            ext = (jax.random.uniform(k_ext, (2,)) - 0.5) * 0.5 * (100.0 * sc.external_noise)
            xfrc = xfrc.at[body.TORSO, 0].add(ext[0]).at[body.TORSO, 2].set(ext[1])
        d_new, tau = physics.step(m, d, v_des, t_max, xfrc)

        finite = jnp.all(jnp.isfinite(d_new.qpos)) & jnp.all(jnp.isfinite(d_new.qvel))
        diverged = c.diverged | ~finite
        h = d_new.xpos[body.TORSO, 2]
        upright = (h > cfg.fall_height_fraction * stand_h) & (jnp.abs(d_new.qpos[2])
                                                               < cfg.fall_pitch_rad)  # fmt: skip
        in_time = (i + 1) * dt <= sc.duration_s
        alive = c.alive & finite & upright
        count = (c.alive & in_time).astype(jnp.float32)  # this step was walked
        omega = d_new.qvel[3:9]
        s_new = physics.read_sensors(m, d_new)
        ff = s_new.foot_force_n
        foot_x = d_new.xipos[jnp.array([body.FOOT_L, body.FOOT_R]), 0]
        feet = detect_steps(c.feet, ff, foot_x, weight_n, count)
        flight_run = jnp.where(jnp.all(feet.in_air), c.flight_run_s + dt, 0.0)
        if cfg.max_flight_s != float("inf"):
            alive = alive & (flight_run <= cfg.max_flight_s)

        row = jnp.concatenate([jnp.stack([
            jnp.abs(tau).sum(), jnp.abs(d_new.qacc[1]), jnp.abs(d_new.qpos[2]), jnp.abs(push),
            jnp.abs(tau * omega).sum(), 1.0, jnp.all(feet.in_air).astype(jnp.float32)]),
            jnp.abs(tau), t_max.sum(keepdims=True),
            jnp.abs(d_new.qpos[2] - lean).reshape(1)])  # fmt: skip
        row = jnp.where(jnp.isfinite(row), row, 0.0)
        sums = c.sums + count * row

        x_last = jnp.where(count > 0, d_new.qpos[0], c.x_last)
        fired = (ctrl_state.charge_s == 0.0) & (c.ctrl_state.charge_s > 0.0)
        new = _Carry(d_new, s_new, ctrl_state, integral, alive, diverged, c.t_walked + count * dt,
                     sums, feet, c.x_start, x_last, c.fires + count * fired,
                     flight_run)  # fmt: skip
        rec = Trace(time_s=(i + 1) * dt, qpos=d_new.qpos, foot_force_n=ff,
                    torso_vel_m_s=d_new.qvel[0], push_force_n=push,
                    torque_nm=tau, torque_cap_nm=t_max, alive=alive,
                    neurons=ctrl_state.y)  # fmt: skip
        return new, rec

    steps_idx = jnp.arange(cfg.n_steps)
    if cfg.record_every > 0:

        def chunk(c, i0):
            c, recs = jax.lax.scan(step, c, i0 * cfg.record_every + jnp.arange(cfg.record_every))
            return c, jax.tree.map(lambda a: a[-1], recs)

        n_chunks = cfg.n_steps // cfg.record_every
        c, trace = jax.lax.scan(chunk, carry0, jnp.arange(n_chunks))
    elif cfg.early_exit:

        def walking(ci):
            c, i = ci
            return c.alive & (i < cfg.n_steps) & ((i + 1) * dt <= sc.duration_s)

        c, _ = jax.lax.while_loop(
            walking, lambda ci: (step(*ci)[0], ci[1] + 1), (carry0, jnp.int32(0))
        )
        trace = None
    else:
        c, _ = jax.lax.scan(lambda c, i: (step(c, i)[0], None), carry0, steps_idx)
        trace = None

    n = jnp.maximum(c.sums[5], 1.0)
    last_x = jnp.where(jnp.isfinite(c.x_last), c.x_last, c.x_start)
    distance = last_x - c.x_start
    walked = jnp.maximum(c.t_walked, dt)
    res = Result(
        seconds_walked=c.t_walked,
        fell=~c.alive & ~c.diverged,
        diverged=c.diverged,
        mean_torque_nm=c.sums[0] / n,
        mean_abs_hip_acc_z_m_s2=c.sums[1] / n,
        mean_abs_pitch_rad=c.sums[2] / n,
        mean_abs_pitch_from_push_lean_rad=c.sums[14] / n,
        mean_push_force_n=c.sums[3] / n,
        # sums[0] stays a sum of its own rather than Σ of the six joints' sums: the fitness's p
        # keeps its float32 rounding, so earlier runs resume bit for bit
        torque_integral_nms=c.sums[0] * dt,
        torque_by_joint_nms=c.sums[7:13] * dt,
        torque_cap_integral_nms=c.sums[13] * dt,
        mean_torque_cap_nm=c.sums[13] / n,
        mechanical_work_j=c.sums[4] * dt,
        steps_forward=c.feet.steps[0],
        steps_backward=c.feet.steps[1],
        distance_m=distance,
        mean_velocity_m_s=distance / walked,
        body_mass_kg=params.total_mass_kg(),
        load_kg=params.torso_load_kg,
        hip_height_m=stand_h,
        reflex_fires=c.fires,
        flight_s=c.sums[6] * dt,
    )
    return res, trace


# On the CPU backend one vmapped batch of about a thousand walks or more can deadlock (seen
# with jaxlib 0.10.2 on 2 cores, 2000 walks): MJX's batched Cholesky becomes one LAPACK FFI call
# whose ParallelBatchMap waits on the XLA Eigen pool that its callers already occupy (every
# pool thread parked in BlockingCounter::Wait under lapack_spotrf_ffi, process at 0 % CPU).
# Sub-batches keep each call small; a CPU's throughput stops growing past ~100 walks anyway.
CPU_WALK_CHUNK = 128


def map_walks(fn, scenarios, *args, chunk: int | None = None):
    """`vmap(fn, (0, None, …))(scenarios, *args)`; on the CPU backend a `lax.map` over
    sub-batches of `chunk` (default CPU_WALK_CHUNK) walks instead, with the same results."""
    n = jax.tree.leaves(scenarios)[0].shape[0]
    chunk = CPU_WALK_CHUNK if chunk is None else chunk
    if jax.default_backend() != "cpu" or n <= chunk:
        return jax.vmap(fn, (0,) + (None,) * len(args))(scenarios, *args)
    return jax.lax.map(lambda s: fn(s, *args), scenarios, batch_size=chunk)


def make_batched_rollout(cfg: SimConfig, base_model: mjx.Model | None = None):
    """jit(vmap(rollout)) over a flat batch of scenarios: `run(scenarios) -> (Result, Trace)`."""
    m = body.base_model() if base_model is None else base_model

    @jax.jit
    def run(scenarios: Scenario):
        return map_walks(lambda sc: rollout(m, sc, cfg), scenarios)

    return run
