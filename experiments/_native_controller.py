"""Native-MuJoCo (CPU) closed-loop baseline for experiments/bench.py: a numpy port of the §4 leg
controller, the Fig. 2 implicit velocity servo, the §5.1 push controller and the equation (2)
fitness terms, stepped with `mujoco.mj_step` (threads or processes) or `mujoco.rollout`.

Imports only numpy, mujoco and the standard library at module level, so spawned worker processes
never initialise JAX (on a GPU host that would grab the GPU from every worker). Constants are
passed in as a plain dict built by `constants()` in the parent.

Per physics step and rollout it computes what `tangojax.sim.rollout` computes for the fitness:
sensors → controller.step with the paper's wiring, controller.PAPER (all 24 CTRNN neurons of
equation (1), winner-take-all, gating, stepping reflex, Ω noise) → I-P push force (one-sided) →
servo split into motor ctrl + per-step joint damping (written into that rollout's own MjModel) →
mj_step → torque, fall test, Σ|τ|, Σ|z̈|, Σ|pitch|, Σ|F|. Not computed natively (not used by
equation (2)): step counting, distance, work, the equation (3)/(4) noise draws (the paper's
evolution runs at e = 0).
"""

from __future__ import annotations

import os
import threading
import time

import mujoco
import numpy as np

DESCRIPTION = (
    "numpy port of tangojax.controller.step vectorised over a chunk of rollouts (24 CTRNN "
    "neurons of eq. (1): winner-take-all, gating, stepping reflex, Omega noise), §5.1 I-P push "
    "force, Fig. 2 implicit velocity servo (motor ctrl + per-step dof_damping written into each "
    "rollout's own MjModel), fall test and the eq. (2) fitness sums; touch sensors give the foot "
    "forces; hip z acceleration = Δqvel/dt; no step counting, distance, work or eq. (3)/(4) noise"
)


def constants() -> dict:
    """Every constant the port needs, read from tangojax (call in the parent process only)."""
    from tangojax import body, controller, ctrnn, physics, sim

    c = controller
    names = ("WIN COM SH WH HV HT KV AV FWD BWD DEC STR WTA_SELF WTA_CROSS WTA_INPUT "
             "CONTACT_FORCE_N FORCE_REF_N PULSE_STATE PULSE_TAU_SPAN").split()  # fmt: skip
    out = {n: getattr(c, n) for n in names}
    out.update(
        V_SCALE_RAD_S=np.asarray(c.V_SCALE_RAD_S, np.float64),
        T_SCALE_NM=np.asarray(c.T_SCALE_NM, np.float64),
        NETWORK_DT=ctrnn.NETWORK_DT,
        PHYSICS_DT_S=ctrnn.PHYSICS_DT_S,
        NOISE_AMPLITUDE=ctrnn.NOISE_AMPLITUDE,
        SERVO_GAIN_NMS=np.asarray(physics.SERVO_GAIN_NMS, np.float64),
        TIMESTEP_S=body.TIMESTEP_S,
        TORSO=body.TORSO,
        GRAVITY_M_S2=sim.GRAVITY_M_S2,
    )
    return out


# --- Controller ------------------------------------------------------------------------------


def controller_step(k: dict, p: dict, y, charge_s, sensors: dict, noise):
    """One update of tangojax.controller.step for a batch: returns (y, charge_s, v_des, t_max).

    p: controller parameters with a leading batch axis (from controller.from_genes);
    y (B, 2, 12), charge_s (B, 2); sensors: pitch, rate, vx (B,), q, qd (B, 2, 3), ff (B, 2);
    noise: Ω, (B, 2, 12). v_des, t_max: (B, 6) in (left hip, knee, ankle, right …) order.
    """
    WIN, COM, SH, WH, HV, HT, KV, AV = (k[n] for n in "WIN COM SH WH HV HT KV AV".split())
    FWD, BWD, DEC, STR = k["FWD"], k["BWD"], k["DEC"], k["STR"]
    gain = p["gain"][:, None, :]

    def act(y):
        a = np.tanh(gain * y)
        s = 0.5 * (1.0 + np.tanh(y[:, :, WIN]))
        a[:, :, SH] *= 1.0 - np.clip(1.0 - s, 0.0, 1.0)
        a[:, :, WH] *= 1.0 - np.clip(s, 0.0, 1.0)
        return a, s

    a, s = act(y)
    o = a[:, ::-1]
    q, qd, ff = sensors["q"], sensors["qd"], sensors["ff"]
    hip, hip_vel, ankle = q[:, :, 0], qd[:, :, 0], q[:, :, 2]
    pressure = ff / k["FORCE_REF_N"]
    contact = np.tanh(np.maximum(ff, 0.0) / k["CONTACT_FORCE_N"])
    pitch = sensors["pitch"][:, None]
    rate = sensors["rate"][:, None]
    vx = sensors["vx"][:, None]
    wc, wsh, wwh, whv = p["w_com"], p["w_stance_hip"], p["w_swing_hip"], p["w_hip_vel"]
    col = lambda w, i: w[:, i : i + 1]  # noqa: E731  (B, 1) for broadcasting over legs
    v_hip_prev = k["V_SCALE_RAD_S"][0] * a[:, :, HV]
    drive = np.zeros_like(y)
    yw = np.tanh(y[:, :, WIN])
    drive[:, :, WIN] = (k["WTA_SELF"] * yw - k["WTA_CROSS"] * yw[:, ::-1]
                        + k["WTA_INPUT"] * (contact - contact[:, ::-1]))  # fmt: skip
    drive[:, :, COM] = col(wc, 0) * pitch + col(wc, 1) * rate + col(wc, 2) * hip + col(wc, 3) * vx
    drive[:, :, SH] = col(wsh, 0) * pitch + col(wsh, 1) * rate
    drive[:, :, WH] = col(wwh, 0) * hip + col(wwh, 1) * o[:, :, COM]
    drive[:, :, HV] = (col(whv, 0) * a[:, :, SH] + col(whv, 1) * a[:, :, WH]
                       + col(whv, 2) * a[:, :, FWD] + col(whv, 3) * a[:, :, BWD])  # fmt: skip
    drive[:, :, HT] = col(p["w_hip_torque"], 0) * (hip_vel - v_hip_prev)
    drive[:, :, KV] = col(p["w_knee"], 0) * pressure + col(p["w_knee"], 1) * a[:, :, BWD]
    drive[:, :, AV] = col(p["w_ankle"], 0) * ankle + col(p["w_ankle"], 1) * a[:, :, COM]
    drive[:, :, DEC] = col(p["w_decay"], 0) * o[:, :, COM]
    drive[:, :, STR] = col(p["w_strength"], 0) * o[:, :, COM]
    slow = 1.0 + k["PULSE_TAU_SPAN"] * np.abs(a[:, :, DEC])
    tau = np.repeat(p["tau"][:, None, :], 2, axis=1)
    tau[:, :, FWD] *= slow
    tau[:, :, BWD] *= slow
    y_new = y + (k["NETWORK_DT"] / tau) * (-y + drive + noise)

    charged = charge_s >= p["recharge_s"][:, :1]
    swing = s < 0.5
    fwd = charged & swing & (o[:, :, COM] > p["reflex_threshold"][:, :1])
    bwd = charged & swing & (o[:, :, COM] < -p["reflex_threshold"][:, 1:2]) & ~fwd
    pulse = k["PULSE_STATE"] * np.abs(a[:, :, STR])
    y_new[:, :, FWD] = np.where(fwd, pulse, y_new[:, :, FWD])
    y_new[:, :, BWD] = np.where(bwd, -pulse, y_new[:, :, BWD])
    loaded = contact > 0.5
    charge = np.where(fwd | bwd, 0.0, charge_s + np.where(loaded, k["PHYSICS_DT_S"], 0.0))
    charge = np.minimum(charge, 1e3)

    a_new, _ = act(y_new)
    v_des = k["V_SCALE_RAD_S"] * a_new[:, :, [HV, KV, AV]]
    t_max = k["T_SCALE_NM"] * np.abs(a_new[:, :, [HT, KV, AV]])
    b = y.shape[0]
    return y_new, charge, v_des.reshape(b, 6), t_max.reshape(b, 6)


def init_state(b: int, k: dict):
    """Controller rest state of tangojax.controller.init_state for b rollouts: (y, charge_s)."""
    y = np.zeros((b, 2, 12))
    y[:, 0, k["WIN"]] = 4.0
    y[:, 1, k["WIN"]] = -4.0
    return y, np.full((b, 2), 1e3)


# --- Models ---------------------------------------------------------------------------------


def compile_model(xml: str, iterations: int, ls_iterations: int) -> mujoco.MjModel:
    """MjModel of one body's MJCF plus a touch sensor (capsule site around each foot)."""
    spec = mujoco.MjSpec.from_string(xml)
    for side in "lr":
        g = spec.geom(f"foot_{side}")
        r, half = float(g.size[0]), float(g.size[1])
        spec.body(f"foot_{side}").add_site(
            name=f"touch_{side}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, pos=g.pos, quat=g.quat,
            size=[2.0 * r, half + r, 0.0],
        )  # fmt: skip
        spec.add_sensor(name=f"touch_{side}", type=mujoco.mjtSensor.mjSENS_TOUCH,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"touch_{side}")  # fmt: skip
    m = spec.compile()
    m.opt.iterations = iterations
    m.opt.ls_iterations = ls_iterations
    return m


def build_models(xmls: list[str], body_index: np.ndarray, iterations: int, ls_iterations: int):
    """One MjModel per rollout (own copy: damping is written per step), compiled once per body."""
    import copy

    compiled = [compile_model(x, iterations, ls_iterations) for x in xmls]
    return [copy.copy(compiled[i]) for i in body_index]


# --- Closed loop ----------------------------------------------------------------------------


class SerialStepper:
    """mj_step each rollout of a chunk in turn (one thread); keeps a (model, data) per rollout."""

    def __init__(self, models, k):
        self.models = models
        self.datas = [mujoco.MjData(m) for m in models]
        for m, d in zip(models, self.datas, strict=True):
            mujoco.mj_forward(m, d)
        t = k["TORSO"]
        self.views = [(m, d, m.dof_damping, d.ctrl, d.xfrc_applied[t], d.qpos, d.qvel, d.sensordata)
                      for m, d in zip(models, self.datas, strict=True)]  # fmt: skip

    def state(self):
        """(qpos (B, 9), qvel (B, 9), foot force (B, 2)) of the current data."""
        qpos = np.stack([d.qpos for d in self.datas])
        qvel = np.stack([d.qvel for d in self.datas])
        ff = np.stack([d.sensordata[:2] for d in self.datas])
        return qpos, qvel, ff

    def step(self, ctrl, damping, push, qpos, qvel, ff, active=None):
        """Write ctrl (B, 6), hinge damping (B, 6), push (B,); step; refresh qpos/qvel/ff.

        active: indices to step (None = all); the others keep their state.
        """
        step = mujoco.mj_step
        views = self.views
        for i in range(len(views)) if active is None else active:
            m, d, dv, cv, xv, qv, vv, sv = views[i]
            dv[3:9] = damping[i]
            cv[:] = ctrl[i]
            xv[0] = push[i]
            step(m, d)
            qpos[i] = qv
            qvel[i] = vv
            ff[i] = sv[:2]


class RolloutStepper:
    """`mujoco.rollout` with nstep=1 per physics step: C++ threads over a list of MjModel.

    The state passed in and out is mjSTATE_FULLPHYSICS (time, qpos, qvel); control is
    mjSTATE_CTRL | mjSTATE_XFRC_APPLIED. No solver warm start carries over between calls.
    """

    def __init__(self, models, k, nthread: int):
        from mujoco import rollout as mj_rollout

        self.models = models
        self.nthread = max(1, nthread)
        self.datas = [mujoco.MjData(models[0]) for _ in range(self.nthread)]
        self.pool = mj_rollout.Rollout(nthread=self.nthread if self.nthread > 1 else 0)
        m0 = models[0]
        full = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
        self.spec = mujoco.mjtState.mjSTATE_CTRL.value | mujoco.mjtState.mjSTATE_XFRC_APPLIED.value
        self.nstate = mujoco.mj_stateSize(m0, full)
        b = len(models)
        self.x = np.empty((b, self.nstate))
        self.ff0 = np.empty((b, 2))
        for i, m in enumerate(models):
            d = mujoco.MjData(m)
            mujoco.mj_forward(m, d)
            mujoco.mj_getState(m, d, self.x[i], full)
            self.ff0[i] = d.sensordata[:2]
        self.u = np.zeros((b, 1, mujoco.mj_stateSize(m0, self.spec)))
        self.push_col = m0.nu + 6 * k["TORSO"]  # xfrc_applied[torso, 0] after the nu ctrl
        self.out = np.empty((b, 1, self.nstate))
        self.sens = np.empty((b, 1, m0.nsensordata))
        self.damp = [m.dof_damping for m in models]
        self.nq, self.nv = m0.nq, m0.nv

    def state(self):
        nq, nv = self.nq, self.nv
        return self.x[:, 1 : 1 + nq].copy(), self.x[:, 1 + nq : 1 + nq + nv].copy(), self.ff0.copy()

    def step(self, ctrl, damping, push, qpos, qvel, ff, active=None):
        if active is None or len(active) == len(self.models):
            models, x, u, out, sens, damp = (
                self.models,
                self.x,
                self.u,
                self.out,
                self.sens,
                damping,
            )
            for dv, row in zip(self.damp, damping, strict=True):
                dv[3:9] = row
        else:  # early exit: step only the rollouts still walking
            if len(active) == 0:
                return
            models = [self.models[i] for i in active]
            x, u = self.x[active], self.u[active]
            out, sens = self.out[: len(active)], self.sens[: len(active)]
            damp = damping[active]
            for i, row in zip(active, damp, strict=True):
                self.damp[i][3:9] = row
        nu = ctrl.shape[1]
        u[:, 0, :nu] = ctrl if active is None or u is self.u else ctrl[active]
        u[:, 0, self.push_col] = push if active is None or u is self.u else push[active]
        chunk = max(1, len(models) // (self.nthread * 10))
        self.pool.rollout(models, self.datas, x, u, control_spec=self.spec, skip_checks=True,
                          nstep=1, state=out, sensordata=sens, chunk_size=chunk)  # fmt: skip
        rows = slice(None) if x is self.x else active
        self.x[rows] = out[:, 0]
        nq, nv = self.nq, self.nv
        qpos[rows] = self.x[rows, 1 : 1 + nq]
        qvel[rows] = self.x[rows, 1 + nq : 1 + nq + nv]
        ff[rows] = sens[:, 0, :2]

    def close(self):
        self.pool.close()


ROLLOUT = ("target_velocity_m_s", "weight_n", "stand_h_m")  # scenario entries with a batch axis
SCENARIO_CONSTANTS = ("base_damping", "push_kp_n_s_m", "push_ki_n_m", "push_max_n",
                      "push_one_sided", "fall_height_fraction", "fall_pitch_rad")  # fmt: skip


def closed_loop(stepper, k: dict, p: dict, sc: dict, n_steps: int, seed: int,
                early_exit: bool = False) -> dict:  # fmt: skip
    """Run n_steps of the closed loop over the stepper's rollouts; returns per-rollout totals.

    early_exit: stop stepping a rollout once it has fallen (what a CPU user would do; nothing
    accrues after a fall); the default steps every rollout to the end, like the JAX lockstep.

    sc: target_velocity_m_s, weight_n, stand_h_m (B,) and push / fall settings (floats).
    """
    dt = k["TIMESTEP_S"]
    gain = k["SERVO_GAIN_NMS"]
    rng = np.random.default_rng(seed)
    qpos, qvel, ff = stepper.state()
    b = qpos.shape[0]
    y, charge = init_state(b, k)
    integral = np.zeros(b)
    alive = np.ones(b, bool)
    diverged = np.zeros(b, bool)
    sums = np.zeros((b, 5))  # Σ|τ|, Σ|z̈|, Σ|pitch|, Σ|F|, count
    lim = 2.0 * sc["push_max_n"] / max(sc["push_ki_n_m"], 1e-9)
    if sc["push_one_sided"]:  # sim.push_bounds: force and integral limits, × their maxima
        side = np.sign(sc["target_velocity_m_s"])
        lo, hi = np.minimum(side, 0.0), np.maximum(side, 0.0)
    else:
        lo, hi = -1.0, 1.0
    amp = k["NOISE_AMPLITUDE"]
    stepped = 0  # physics steps actually taken (fewer than b × n_steps with early_exit)
    for _ in range(n_steps):
        sensors = dict(
            pitch=qpos[:, 2],
            rate=qvel[:, 2],
            vx=qvel[:, 0],
            q=qpos[:, 3:9].reshape(b, 2, 3),
            qd=qvel[:, 3:9].reshape(b, 2, 3),
            ff=ff,
        )
        noise = rng.uniform(-amp, amp, y.shape)
        y, charge, v_des, t_max = controller_step(k, p, y, charge, sensors, noise)
        err = sc["target_velocity_m_s"] - qvel[:, 0]
        # sim.rollout's I-P law: F = Ki·∫err dt − Kp·v within [lo, hi] × the limits
        integral = np.clip(integral + err * dt, lo * lim, hi * lim)
        push = np.clip(sc["push_ki_n_m"] * integral - sc["push_kp_n_s_m"] * qvel[:, 0],
                       lo * sc["push_max_n"], hi * sc["push_max_n"])  # fmt: skip
        explicit = gain * (v_des - qvel[:, 3:9])
        sat = np.abs(explicit) >= t_max
        ctrl = np.where(sat, np.sign(explicit) * t_max, gain * v_des)
        damping = sc["base_damping"] + np.where(sat, 0.0, gain)
        vz_old = qvel[:, 1].copy()
        active = np.flatnonzero(alive) if early_exit else None
        stepped += b if active is None else len(active)
        stepper.step(ctrl, damping, push, qpos, qvel, ff, active)
        tau = np.where(sat, ctrl, gain * (v_des - qvel[:, 3:9]))
        finite = np.isfinite(qpos).all(1) & np.isfinite(qvel).all(1)
        diverged |= ~finite
        h = sc["stand_h_m"] + qpos[:, 1]
        upright = (h > sc["fall_height_fraction"] * sc["stand_h_m"]) & (
            np.abs(qpos[:, 2]) < sc["fall_pitch_rad"])  # fmt: skip
        count = alive.astype(np.float64)
        alive &= finite & upright
        row = np.stack([np.abs(tau).sum(1), np.abs((qvel[:, 1] - vz_old) / dt),
                        np.abs(qpos[:, 2]), np.abs(push), np.ones(b)], 1)  # fmt: skip
        sums += count[:, None] * np.where(np.isfinite(row), row, 0.0)
    n = np.maximum(sums[:, 4], 1.0)
    t = sums[:, 4] * dt
    fit = (
        t
        / (1 + sums[:, 0] / n)
        / (1 + sums[:, 1] / n)
        / (1 + sums[:, 2] / n)
        / (1 + sums[:, 3] / n)
    )
    fit = np.where(diverged | ~np.isfinite(fit), 0.0, fit)
    return dict(seconds_walked=t, fell=~alive & ~diverged, diverged=diverged, fitness=fit,
                mean_torque_nm=sums[:, 0] / n, mean_abs_hip_acc_z_m_s2=sums[:, 1] / n,
                mean_abs_pitch_rad=sums[:, 2] / n, mean_push_force_n=sums[:, 3] / n,
                qpos=qpos.copy(), stepped=np.array([stepped]))  # fmt: skip


def _take(d: dict, idx) -> dict:
    """Rows idx of every per-rollout entry (arrays with a leading batch axis, keys in ROLLOUT)."""
    return {key: v[idx] if key in ROLLOUT or key not in SCENARIO_CONSTANTS else v
            for key, v in d.items()}  # fmt: skip


def _merge(parts: list[dict]) -> dict:
    return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}


# --- The three ways to run a batch -------------------------------------------------------------


def run_rollout(models, k, p, sc, n_steps, nthread, seed=0, early_exit=False):
    """`mujoco.rollout` nstep=1 per step; -> (totals, loop wall s, setup s)."""
    t0 = time.perf_counter()
    stepper = RolloutStepper(models, k, nthread)
    t1 = time.perf_counter()
    try:
        out = closed_loop(stepper, k, p, sc, n_steps, seed, early_exit)
    finally:
        stepper.close()
    return out, time.perf_counter() - t1, t1 - t0


def run_threads(models, k, p, sc, n_steps, nthread, seed=0, early_exit=False):
    """Python threads, each owning a contiguous chunk of (MjModel, MjData) and its own loop."""
    t0 = time.perf_counter()
    chunks = [c for c in np.array_split(np.arange(len(models)), max(1, nthread)) if len(c)]
    steppers = [SerialStepper([models[i] for i in c], k) for c in chunks]
    results = [None] * len(chunks)
    errors = []

    def work(j):
        try:
            c = chunks[j]
            pj, sj = _take(p, c), _take(sc, c)
            results[j] = closed_loop(steppers[j], k, pj, sj, n_steps, seed + j, early_exit)
        except BaseException as e:  # noqa: BLE001 (re-raised in the caller)
            errors.append(e)

    threads = [threading.Thread(target=work, args=(j,)) for j in range(len(chunks))]
    t1 = time.perf_counter()
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    wall = time.perf_counter() - t1
    if errors:
        raise errors[0]
    return _merge(results), wall, t1 - t0


def _process_worker(xmls, body_index, it, ls, k, p, sc, n_steps, seed, early_exit, barrier,
                    queue):  # fmt: skip
    """Spawned worker: build its models, wait for everyone, run its chunk, report."""
    os.environ["JAX_PLATFORMS"] = "cpu"  # in case anything imports JAX here: never the GPU
    try:
        stepper = SerialStepper(build_models(xmls, body_index, it, ls), k)
        barrier.wait()
        t0 = time.perf_counter()
        out = closed_loop(stepper, k, p, sc, n_steps, seed, early_exit)
        queue.put((seed, out, time.perf_counter() - t0, None))
    except BaseException as e:  # noqa: BLE001
        barrier.abort()
        queue.put((seed, None, 0.0, f"{type(e).__name__}: {e}"))


def run_processes(xmls, body_index, it, ls, k, p, sc, n_steps, nproc, seed=0, early_exit=False):
    """Spawned processes, each owning a chunk of rollouts (no GIL); -> (totals, wall s, setup s).

    Wall time runs from the moment every worker has built its models to the last result back.
    """
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    chunks = [c for c in np.array_split(np.arange(len(body_index)), max(1, nproc)) if len(c)]
    barrier = ctx.Barrier(len(chunks) + 1)
    queue = ctx.Queue()
    t0 = time.perf_counter()
    procs = [
        ctx.Process(
            target=_process_worker,
            daemon=True,
            args=(
                xmls,
                body_index[c],
                it,
                ls,
                k,
                _take(p, c),
                _take(sc, c),
                n_steps,
                seed + j,
                early_exit,
                barrier,
                queue,
            ),  # fmt: skip
        )
        for j, c in enumerate(chunks)
    ]
    for pr in procs:
        pr.start()
    try:
        try:
            barrier.wait(timeout=600)
        except threading.BrokenBarrierError:
            try:
                msg = queue.get(timeout=60)[3]
            except Exception:  # noqa: BLE001
                msg = "a worker did not reach the start"
            raise RuntimeError(f"native worker failed: {msg}") from None
        t1 = time.perf_counter()
        got = [queue.get(timeout=86400) for _ in procs]
        wall = time.perf_counter() - t1
    finally:
        for pr in procs:
            pr.join(timeout=10)
            if pr.is_alive():
                pr.terminate()
    bad = [g[3] for g in got if g[3]]
    if bad:
        raise RuntimeError(f"native worker failed: {bad[0]}")
    got.sort(key=lambda g: g[0])
    return _merge([g[1] for g in got]), wall, t1 - t0
