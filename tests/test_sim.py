"""Pushed-walk rollout: falling time, push controller, step counter, noise e = 0, NaN isolation."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

from tangojax import body, fitness, genome, sim

CFG = sim.SimConfig(seconds=2.0, record_every=1)


@pytest.fixture(scope="module")
def traced():
    """jit(rollout) with a per-step trace, compiled once for this module."""
    return jax.jit(lambda m, sc: sim.rollout(m, sc, CFG))


def falling_genes():
    # a controller that commands nothing: all output scales at the bottom of their ranges
    g = genome.handset().copy()
    g[body.NUM_GENES :] = 0.0
    return g


def test_fall_time_equals_seconds_walked(base_model, traced):
    sc = sim.scenario(falling_genes(), jax.random.PRNGKey(0), 0.3)
    res, tr = traced(base_model, sc)
    alive = np.asarray(tr.alive)
    assert not alive[-1], "this genome should fall within 2 s"
    t_fall = float(np.asarray(tr.time_s)[np.argmin(alive)])
    assert bool(res.fell) and not bool(res.diverged)
    assert float(res.seconds_walked) == pytest.approx(t_fall, abs=1e-6)
    f = float(fitness.fitness_from_result(res))
    assert np.isfinite(f) and 0 < f < t_fall  # every factor of eq. (2) but t is below 1


@pytest.mark.parametrize("genes", [genome.handset(), falling_genes()], ids=["walks", "falls"])
def test_torque_by_joint_integrates_each_joints_trace(base_model, traced, genes):
    """Σ over the walked steps of |τ| of each joint × dt (a walk that falls stops counting at
    its fall), and the six add up to the total ∫Σ|τ|dt; likewise ∫Σ cap dt of the motors' cap."""
    res, tr = traced(base_model, sim.scenario(genes, jax.random.PRNGKey(1), 0.2))
    alive = np.asarray(tr.alive)
    walked = np.concatenate([[True], alive[:-1]])  # step i counts if up before it
    want = (np.abs(np.asarray(tr.torque_nm)) * walked[:, None]).sum(0) * body.TIMESTEP_S
    by_joint = np.asarray(res.torque_by_joint_nms)
    np.testing.assert_allclose(by_joint, want, rtol=1e-4)
    assert by_joint.sum() == pytest.approx(float(res.torque_integral_nms), rel=1e-5)
    assert (by_joint > 0).all() and alive.all() != bool(res.fell)
    # The cap the network set, summed the same way. The servo keeps to it but for a few steps:
    # its implicit damping acts on the next velocity, which a contact impulse can move by more
    # than the explicit test foresaw (up to ~50 N·m over the cap, on 0.9 % / 2.5 % of these steps).
    tau, cap = np.abs(np.asarray(tr.torque_nm)), np.asarray(tr.torque_cap_nm)
    assert np.mean(tau > cap + 1e-3) < 0.05 and np.any(tau < 0.5 * cap)
    assert float(res.torque_integral_nms) < float(res.torque_cap_integral_nms)
    want_cap = (cap * walked[:, None]).sum() * body.TIMESTEP_S
    assert float(res.torque_cap_integral_nms) == pytest.approx(want_cap, rel=1e-4)
    # its mean, p of equation (2) with torque_measure "cap", is over the same walked steps
    mean_cap = cap.sum(1)[walked].mean()
    assert float(res.mean_torque_cap_nm) == pytest.approx(mean_cap, rel=1e-4)
    assert float(res.mean_torque_cap_nm) > float(res.mean_torque_nm)
    p = {m: float(fitness.fitness_terms(res, "si", m)[1]) for m in fitness.TORQUE_MEASURES}
    assert p == {"applied": float(res.mean_torque_nm), "cap": float(res.mean_torque_cap_nm)}


def test_a_load_is_reported_and_priced_by_the_unloaded_units(base_model, traced):
    """A 100 % load doubles the body's mass; "unloaded" units then measure p and f against the
    body's own weight (twice what "body" units give), and agree with them when nothing is
    carried."""
    g, key = genome.handset(), jax.random.PRNGKey(3)
    load = float(sim.load_kg(g, 100.0))
    res0, _ = traced(base_model, sim.scenario(g, key, 0.2))
    res, _ = traced(base_model, sim.scenario(g, key, 0.2, load_kg=load))
    assert float(res0.load_kg) == 0.0 and float(res.load_kg) == pytest.approx(load, rel=1e-6)
    assert float(res.body_mass_kg) == pytest.approx(2 * float(res0.body_mass_kg), rel=1e-5)
    assert float(res.mean_torque_nm) > 1.2 * float(res0.mean_torque_nm)  # it has more to hold up
    body_u, unl = fitness.fitness_terms(res, "body"), fitness.fitness_terms(res, "unloaded")
    for i in (1, 4):  # p and f: twice; t, z and x: the same
        assert float(unl[i]) == pytest.approx(2 * float(body_u[i]), rel=1e-5)
    for i in (0, 2, 3):
        assert float(unl[i]) == float(body_u[i])
    same = zip(fitness.fitness_terms(res0, "body"), fitness.fitness_terms(res0, "unloaded"),
               strict=True)  # fmt: skip
    assert all(float(a) == float(b) for a, b in same)
    fit = {u: float(fitness.fitness_from_result(res, u)) for u in ("body", "unloaded")}
    assert fit["unloaded"] < fit["body"]


def test_push_controller_reaches_target_on_rigid_body(base_model, traced):
    """Joints welded (huge armature), no gravity, no contacts: a 42 kg mass under the PI push."""
    m = base_model
    arm = jnp.asarray(m.dof_armature).at[3:].set(1e9)
    flags = m.opt.disableflags | mjx.DisableBit.CONTACT | mjx.DisableBit.GRAVITY
    rigid = m.replace(dof_armature=arm, opt=m.opt.replace(disableflags=flags))
    for target in (0.25, -0.15):
        sc = sim.scenario(genome.handset(), jax.random.PRNGKey(1), target)
        res, tr = traced(rigid, sc)
        v = np.asarray(tr.torso_vel_m_s)
        assert v[-1] == pytest.approx(target, rel=0.01)  # within 1 % after 2 s
        assert np.all(np.abs(v) <= abs(target) * 1.01)  # no overshoot
        assert float(res.mean_push_force_n) > 0
        assert np.all(np.sign(target) * np.asarray(tr.push_force_n) >= 0)  # a push never pulls


def test_push_is_one_sided(base_model, traced):
    """The push cannot pull: a body falling forward faster than the target gets no brake from it,
    and a 0 m/s target means no force at all."""
    assert CFG.push_one_sided
    sc = sim.scenario(falling_genes(), jax.random.PRNGKey(2), 0.1)
    _, tr = traced(base_model, sc)
    push, v = np.asarray(tr.push_force_n), np.asarray(tr.torso_vel_m_s)
    assert np.all(push >= 0)
    assert np.any(v > 0.2), "the slack body should topple forward faster than the target"
    assert np.all(push[v > 0.2] == 0)  # I-P would ask for a pull here; the push gives nothing
    _, tr0 = traced(base_model, sim.scenario(genome.handset(), jax.random.PRNGKey(2), 0.0))
    assert np.all(np.asarray(tr0.push_force_n) == 0)


def test_push_rises_to_its_cap_against_a_body_that_does_not_move(base_model):
    """Every joint and the root's slide welded: v stays 0, so the I-P push grows as Ki·v_t·t and
    stops at push_max_n, here above the default 250 N that a brace held off (session 38)."""
    m = base_model
    arm = jnp.asarray(m.dof_armature).at[:].set(1e12)
    flags = m.opt.disableflags | mjx.DisableBit.CONTACT | mjx.DisableBit.GRAVITY
    stuck = m.replace(dof_armature=arm, opt=m.opt.replace(disableflags=flags))
    cfg = sim.SimConfig(seconds=2.0, record_every=1, push_max_n=300.0)
    sc = sim.scenario(genome.handset(), jax.random.PRNGKey(1), 0.25)
    _, tr = jax.jit(lambda mm, s: sim.rollout(mm, s, cfg))(stuck, sc)
    push, v = np.asarray(tr.push_force_n), np.asarray(tr.torso_vel_m_s)
    t = np.arange(1, push.size + 1) * body.TIMESTEP_S * cfg.record_every
    assert np.abs(v).max() < 1e-3
    rising = t < 1.2  # Ki·v_t = 900 × 0.25 = 225 N/s reaches 300 N at 1.33 s
    np.testing.assert_allclose(push[rising], cfg.push_ki_n_m * 0.25 * t[rising], rtol=0.02, atol=1)
    assert push.max() == pytest.approx(300.0) and push[-1] == pytest.approx(300.0)
    assert np.sum(push > sim.SimConfig().push_max_n) > 0.25 * push.size


def test_step_counter_counts_scripted_gait():
    """Alternating touchdowns every 0.4 s, landing foot 0.2 m ahead: one forward step each."""
    w = 400.0
    dt = body.TIMESTEP_S
    fs = sim.FootState(jnp.zeros(2, bool), jnp.zeros(2), jnp.zeros(2))
    det = jax.jit(sim.detect_steps)
    x = np.array([0.0, 0.0])
    n_expected = 0
    for k in range(int(4.0 / dt)):
        t = k * dt
        phase = int(t / 0.4)
        swing = phase % 2  # this foot is in the air for the first 0.3 s of the phase
        ff = np.array([w / 2, w / 2])
        if (t % 0.4) < 0.3 and phase > 0:
            ff[swing] = 0.0
            x[swing] = x[1 - swing] + 0.2  # swings ahead
        if phase > 0 and abs((t % 0.4) - 0.3) < dt / 2:
            n_expected += 1
        fs = det(fs, jnp.asarray(ff), jnp.asarray(x), w, 1.0)
    assert n_expected == 9
    assert float(fs.steps[0]) == n_expected and float(fs.steps[1]) == 0
    # the same gait walked backwards counts backward steps; a short hop (< MIN_AIR_S) counts none
    fs2 = sim.FootState(jnp.ones(2, bool).at[1].set(False), jnp.array([1.0, 0.0]), jnp.zeros(2))
    fs2 = det(fs2, jnp.array([w, w]), jnp.array([-0.3, 0.0]), w, 1.0)
    assert float(fs2.steps[1]) == 1
    fs3 = sim.FootState(jnp.ones(2, bool).at[1].set(False), jnp.array([0.02, 0.0]), jnp.zeros(2))
    assert float(det(fs3, jnp.array([w, w]), jnp.array([0.3, 0.0]), w, 1.0).steps.sum()) == 0


def test_zero_noise_is_exactly_the_noiseless_rollout(base_model):
    cfg_noisy = sim.SimConfig(seconds=0.3, noise=True)
    cfg_clean = sim.SimConfig(seconds=0.3, noise=False)
    sc = sim.scenario(genome.handset(), jax.random.PRNGKey(5), 0.2, 0.0, 0.0)
    a, _ = jax.jit(lambda s: sim.rollout(base_model, s, cfg_noisy))(sc)
    b, _ = jax.jit(lambda s: sim.rollout(base_model, s, cfg_clean))(sc)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-5, atol=1e-6)


def test_map_walks_matches_vmap(base_model):
    """CPU sub-batching (lax.map over 2 sub-batches of 3) gives the walks vmap gives. Not bit for
    bit: XLA vectorises another batch size differently, ~3e-7 relative on the torque sums. The
    remainder path is checked on a cheap function below (a third rollout compile costs ~25 s)."""
    cfg = sim.SimConfig(seconds=0.2)
    keys = jax.random.split(jax.random.PRNGKey(5), 6)
    jitter = 0.05 * np.random.default_rng(0).normal(size=(6, sim.NUM_GENES))
    genes = np.clip(genome.handset() + jitter, 0, 1)
    v = jnp.linspace(-0.3, 0.3, 6)
    sc = jax.vmap(sim.scenario)(jnp.asarray(genes), keys, v)

    def walk(s, m):
        return sim.rollout(m, s, cfg)[0]

    a = jax.jit(lambda s, m: jax.vmap(walk, (0, None))(s, m))(sc, base_model)
    b = jax.jit(lambda s, m: sim.map_walks(walk, s, m, chunk=3))(sc, base_model)
    assert float(jnp.ptp(a.distance_m)) > 1e-4  # the six walks differ, so a mix-up would show
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-5, atol=1e-6)


def test_map_walks_keeps_order_with_a_remainder():
    """7 items in sub-batches of 3 (3 + 3 + a remainder of 1), extra arguments broadcast: each
    output row is its own input's, in order."""
    x = jnp.arange(7.0)
    tree = {"a": x, "b": jnp.stack([x, 10 * x], 1)}

    def fn(s, w, c):
        return s["a"] * w + c, s["b"].sum() + s["a"]

    got = jax.jit(lambda t: sim.map_walks(fn, t, 2.0, 1.0, chunk=3))(tree)
    np.testing.assert_array_equal(np.asarray(got[0]), 2.0 * np.arange(7) + 1.0)
    np.testing.assert_array_equal(np.asarray(got[1]), 12.0 * np.arange(7))  # b's row, then a's
    assert sim.map_walks(fn, tree, 2.0, 1.0, chunk=8)[0].shape == (7,)  # n <= chunk: one vmap


LARGE_BATCH = """
import jax, jax.numpy as jnp
from tangojax import fitness, genome
ev = fitness.make_evaluate(fitness.EvalConfig(trials=10, episode_seconds=0.02))
g = jnp.broadcast_to(jnp.asarray(genome.handset()), (100, fitness.NUM_GENES))
f, _ = ev(jax.random.PRNGKey(0), g)
print("ok", f.shape, float(f.mean()))
"""


def test_paper_sized_evaluation_finishes_on_cpu():
    """2000 walks in one evaluation used to deadlock on a 2-core CPU (sim.CPU_WALK_CHUNK)."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", LARGE_BATCH], capture_output=True, text=True,
                       timeout=600)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    assert "ok (100,)" in r.stdout


def test_early_exit_gives_the_lock_step_result(base_model):
    """The while_loop that stops at the fall (default) and the lock-step scan give the same walks:
    one that falls early, one that stands, one cut short by its duration_s; batched, so the
    loop runs on for the walks still standing."""
    genes = jnp.asarray(np.stack([falling_genes(), genome.handset(), genome.handset()]))
    keys = jax.random.split(jax.random.PRNGKey(6), 3)
    sc = jax.vmap(sim.scenario)(genes, keys, jnp.array([0.3, 0.0, 0.2]))
    sc = sc.replace(duration_s=jnp.array([jnp.inf, jnp.inf, 0.4], jnp.float32))
    out = {}
    for early in (True, False):
        cfg = sim.SimConfig(seconds=1.5, early_exit=early)
        out[early] = jax.jit(jax.vmap(lambda s, c=cfg: sim.rollout(base_model, s, c)[0]))(sc)
    a, b = out[True], out[False]
    assert bool(a.fell[0]) and float(a.seconds_walked[0]) < 1.5  # the early exit did happen
    assert float(a.seconds_walked[1]) == pytest.approx(1.5) and not bool(a.fell[1])
    # standing: both feet are up only in the first step, before they touch down (t = 0 has a gap)
    assert 0.0 <= float(a.flight_s[1]) <= 0.0051
    assert np.all((a.flight_s >= 0) & (a.flight_s <= a.seconds_walked + 1e-6))
    assert float(a.seconds_walked[2]) == pytest.approx(0.4)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-5, atol=1e-6)


def test_hop_limit_ends_a_walk_with_both_feet_in_the_air(base_model):
    """SimConfig.max_flight_s: with contacts off the feet never touch, so the walk ends (as a
    fall) the first step both feet have been up longer than the limit; without it, it goes on."""
    m = base_model
    floating = m.replace(
        opt=m.opt.replace(
            disableflags=m.opt.disableflags | mjx.DisableBit.CONTACT | mjx.DisableBit.GRAVITY
        )
    )
    sc = sim.scenario(genome.handset(), jax.random.PRNGKey(7), 0.0)
    cfg = sim.SimConfig(seconds=0.3, max_flight_s=0.05)
    res, _ = jax.jit(lambda s: sim.rollout(floating, s, cfg))(sc)
    # in the air from the first step (the first 0.005 s count as walked before the foot test)
    assert bool(res.fell) and float(res.seconds_walked) == pytest.approx(0.05, abs=0.011)
    assert float(res.flight_s) == pytest.approx(float(res.seconds_walked), abs=0.011)
    free, _ = jax.jit(lambda s: sim.rollout(floating, s, sim.SimConfig(seconds=0.3)))(sc)
    assert not bool(free.fell) and float(free.flight_s) == pytest.approx(0.3, abs=0.011)


def test_a_push_at_the_hip_is_mujocos_force_at_that_point():
    """push_xfrc's "hip" wrench moves the model as MuJoCo's own mj_applyFT of the same force at the
    hip does (native MuJoCo, a bent pose with the torso pitched and 30 kg carried), and it puts
    no generalized force on the torso's pitch hinge, whose axis passes through the hip; at the
    COM it does, F times the COM's height above the hip."""
    import mujoco

    params = body.from_genes(jnp.asarray(genome.handset()[: body.NUM_GENES]))
    mjm = mujoco.MjModel.from_xml_string(body.to_mjcf(params.replace(torso_load_kg=30.0)))
    d = mujoco.MjData(mjm)
    d.qpos[2:] = [0.3, 0.4, -0.6, 0.2, -0.3, -0.2, 0.1]
    mujoco.mj_forward(mjm, d)
    f_n = 40.0
    qfrc = {}
    for point in sim.PUSH_POINTS:
        d.xfrc_applied[:] = np.asarray(sim.push_xfrc(d.xpos, d.xipos, f_n, point))
        mujoco.mj_forward(mjm, d)
        got = d.qacc.copy()
        d.xfrc_applied[:] = 0.0
        at = d.xpos[body.TORSO] if point == "hip" else d.xipos[body.TORSO]
        qfrc[point] = np.zeros(mjm.nv)
        mujoco.mj_applyFT(mjm, d, np.array([f_n, 0, 0]), np.zeros(3), at.copy(), body.TORSO,
                          qfrc[point])  # fmt: skip
        d.qfrc_applied[:] = qfrc[point]
        mujoco.mj_forward(mjm, d)
        np.testing.assert_allclose(got, d.qacc, rtol=1e-6, atol=1e-6)
        d.qfrc_applied[:] = 0.0
    assert qfrc["hip"][0] == pytest.approx(f_n) and qfrc["hip"][2] == pytest.approx(0, abs=1e-9)
    rise_m = d.xipos[body.TORSO, 2] - d.xpos[body.TORSO, 2]
    assert rise_m > 0.1 and abs(qfrc["com"][2]) == pytest.approx(f_n * rise_m, rel=1e-6)
    with pytest.raises(ValueError, match="push_point"):
        sim.push_xfrc(d.xpos, d.xipos, f_n, "toe")


def test_x_from_the_push_lean_is_the_gap_to_the_lean_that_cancels_the_push(base_model, traced):
    """mean_abs_pitch_from_push_lean_rad is the mean over the walked steps of |pitch − θ_c|, θ_c
    the lean at which gravity's moment about the hip cancels the push's (m g z_c sin θ_c +
    F z_c cos θ_c = 0 with m the loaded torso body's mass); unpushed it is plain |pitch|."""
    g = genome.handset()
    load = float(sim.load_kg(g, 50.0))
    res, tr = traced(base_model, sim.scenario(g, jax.random.PRNGKey(4), 0.25, load_kg=load))
    params = body.from_genes(jnp.asarray(g[: body.NUM_GENES])).replace(torso_load_kg=load)
    torso_kg = float(body.apply(base_model, params).body_mass[body.TORSO])
    mw = float(params.waist_mass_kg)
    assert torso_kg == pytest.approx(mw * (1 + body.TORSO_MASS_RATIO) + load, rel=1e-5)
    walked = np.concatenate([[True], np.asarray(tr.alive)[:-1]])
    push, pitch = np.asarray(tr.push_force_n)[walked], np.asarray(tr.qpos)[walked, 2]
    lean = np.asarray(sim.push_lean_rad(jnp.asarray(push), torso_kg))
    assert push.max() > 20.0 and lean.min() < -0.01  # pushed forward: it would lean back
    zc = 0.3  # any height of the torso's COM above the hip: both moments scale with it
    moment = torso_kg * sim.GRAVITY_M_S2 * zc * np.sin(lean) + push * zc * np.cos(lean)
    np.testing.assert_allclose(moment, 0.0, atol=1e-3)
    want = np.abs(pitch - lean).mean()
    assert float(res.mean_abs_pitch_from_push_lean_rad) == pytest.approx(want, rel=1e-4)
    assert float(res.mean_abs_pitch_from_push_lean_rad) != pytest.approx(
        float(res.mean_abs_pitch_rad), rel=1e-3
    )
    np.testing.assert_array_equal(sim.push_lean_rad(jnp.float32(40.0), 30.0, "hip"), 0.0)
    with pytest.raises(ValueError, match="push_point"):
        sim.push_lean_rad(jnp.float32(40.0), 30.0, "toe")
