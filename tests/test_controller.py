"""Controller of §4/§4.1: genes, winner-take-all, gating, stepping reflex, knee, and the hand-set
genome keeping the nominal body upright on MJX."""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

from tangojax import body, controller, physics
from tangojax import controller as C

P = controller.from_genes(jnp.asarray(controller.handset()))
step = jax.jit(controller.step)
L, R = 0, 1


def sensors(force=(200.0, 200.0), pitch=0.0, rate=0.0, angles=None, vx=0.0):
    z = jnp.zeros((2, 3))
    return physics.Sensors(
        pitch_rad=jnp.float32(pitch),
        pitch_rate_rad_s=jnp.float32(rate),
        joint_angle_rad=z if angles is None else jnp.asarray(angles, jnp.float32),
        joint_vel_rad_s=z,
        foot_force_n=jnp.asarray(force, jnp.float32),
        torso_vel_x_m_s=jnp.float32(vx),
        hip_height_m=jnp.float32(0.53),
        hip_acc_z_m_s2=jnp.float32(0.0),
    )


def run(state, s, n, params=P):
    for _ in range(n):
        state, cmd = step(params, state, s)
    return state, cmd


# --- genes ------------------------------------------------------------------------------------


def test_genes_map_onto_their_ranges():
    assert controller.NUM_GENES == sum(r[1] for r in C.GENE_TABLE) == 44
    assert [r[0] for r in C.GENE_TABLE] == list(C.ControllerParams.__dataclass_fields__)
    lo, hi = controller.from_genes(jnp.zeros(44)), controller.from_genes(jnp.ones(44))
    mid = controller.from_genes(jnp.full(44, 0.5))
    ev = list(C.EVOLVED)
    np.testing.assert_allclose(np.asarray(lo.tau)[ev], 0.2, rtol=1e-5)
    np.testing.assert_allclose(np.asarray(hi.tau)[ev], 20.0, rtol=1e-5)
    np.testing.assert_allclose(np.asarray(mid.tau)[ev], 2.0, rtol=1e-5)  # log: geometric mean
    assert float(lo.tau[C.WIN]) == float(hi.tau[C.WIN]) == C.WTA_TAU  # the WTA is not evolved
    np.testing.assert_allclose(np.asarray(lo.gain)[ev], 0.2, rtol=1e-5)
    np.testing.assert_allclose(np.asarray(hi.gain)[ev], 5.0, rtol=1e-5)
    for name in ("w_com", "w_stance_hip", "w_swing_hip", "w_hip_vel", "w_knee", "w_ankle"):
        np.testing.assert_allclose(np.asarray(getattr(lo, name)), -5.0)
        np.testing.assert_allclose(np.asarray(getattr(hi, name)), 5.0)
        np.testing.assert_allclose(np.asarray(getattr(mid, name)), 0.0, atol=1e-6)
    np.testing.assert_allclose(np.asarray(lo.reflex_threshold), 0.05, rtol=1e-5)
    np.testing.assert_allclose(np.asarray(hi.recharge_s), 2.0, rtol=1e-5)
    clipped = controller.from_genes(jnp.full(44, 7.0))  # out-of-range genes are clipped
    np.testing.assert_allclose(np.asarray(clipped.w_com), 5.0)


def test_handset_round_trips_to_its_table():
    g = controller.handset()
    assert g.shape == (44,) and g.dtype == np.float32 and g.min() >= 0.0 and g.max() <= 1.0
    p = controller.from_genes(jnp.asarray(g))
    for name, size, *_, values in C.GENE_TABLE:
        got = np.asarray(getattr(p, name))
        got = got[list(C.EVOLVED)] if name in ("tau", "gain") else got
        np.testing.assert_allclose(got, np.reshape(values, size), rtol=1e-4, atol=1e-5)


def test_from_genes_and_step_vmap_over_a_population():
    genes = jax.random.uniform(jax.random.PRNGKey(0), (5, 44))
    params = jax.vmap(controller.from_genes)(genes)
    states = jax.vmap(controller.init_state)(jax.random.split(jax.random.PRNGKey(1), 5))
    key0 = np.asarray(states.key)
    s = sensors(force=(300.0, 100.0), pitch=0.1, vx=0.2)
    f = jax.jit(jax.vmap(controller.step, in_axes=(0, 0, None)))
    for _ in range(20):
        states, cmd = f(params, states, s)
    assert cmd.v_desired_rad_s.shape == cmd.max_torque_nm.shape == (5, 2, 3)
    assert np.all(np.asarray(cmd.max_torque_nm) >= 0.0)
    assert np.all(np.isfinite(np.asarray(states.y)))
    assert np.ptp(np.asarray(cmd.v_desired_rad_s)[:, L, 0]) > 1e-3  # genomes differ
    assert not np.any(np.all(np.asarray(states.key) == key0, axis=-1))  # Ω's key advances


# --- winner-take-all --------------------------------------------------------------------------


def test_winner_take_all_flips_when_the_stance_foot_unloads():
    st = controller.init_state(jax.random.PRNGKey(0))
    np.testing.assert_allclose(np.asarray(controller.stance(st)), [1.0, 0.0], atol=1e-3)
    st, _ = run(st, sensors((200.0, 200.0)), 40)  # double support: roles kept
    assert float(controller.stance(st)[L]) > 0.99
    st, _ = run(st, sensors((260.0, 140.0)), 40)  # other foot loaded less: still kept
    assert float(controller.stance(st)[L]) > 0.99
    st, _ = run(st, sensors((0.0, 400.0)), 10)  # stance foot lifts: roles swap within 50 ms
    s = np.asarray(controller.stance(st))
    assert s[R] > 0.99 and s[L] < 0.01
    st, _ = run(st, sensors((300.0, 100.0)), 40)  # hysteresis: more pressure alone does not swap
    assert float(controller.stance(st)[R]) > 0.99
    st, _ = run(st, sensors((0.0, 0.0)), 40)  # flight: roles kept
    assert float(controller.stance(st)[R]) > 0.99
    st, _ = run(st, sensors((400.0, 3.0)), 10)  # now the right (stance) foot unloads
    assert float(controller.stance(st)[L]) > 0.99


def test_inhibition_drives_the_stance_hip_to_zero_from_either_sign():
    for pitch in (0.1, -0.1):
        st = controller.init_state(jax.random.PRNGKey(0))
        st, _ = run(st, sensors((200.0, 200.0), pitch=pitch), 10)
        a_sh = float(controller.activations(P, st)[L, C.SH])
        assert a_sh * pitch < 0 and abs(a_sh) > 0.3  # (a): lean forward → hip velocity back
        mags = []
        for _ in range(10):  # left foot lifts: the left network leaves stance
            st, _ = step(P, st, sensors((0.0, 400.0), pitch=pitch))
            mags.append(abs(float(controller.activations(P, st)[L, C.SH])))
        assert mags[-1] < 1e-3 and all(b <= a + 1e-6 for a, b in zip(mags, mags[1:], strict=False))
        assert abs(float(jnp.tanh(st.y[L, C.SH]))) > 0.3  # the state is intact; only gated
        # the swing hip of the new swing leg is released; the new stance leg's is inhibited
        assert abs(float(controller.activations(P, st)[R, C.WH])) < 1e-3


# --- stepping reflex --------------------------------------------------------------------------


def _set(st, leg, neuron, value):
    return st.replace(y=st.y.at[leg, neuron].set(value))


def test_reflex_fires_only_when_charged_and_past_threshold():
    base = _set(controller.init_state(jax.random.PRNGKey(0)), R, C.STR, 1.0)
    pulse = C.PULSE_STATE * np.tanh(float(P.gain[C.STR]) * 1.0)
    s = sensors((200.0, 200.0))
    fired, _ = step(P, _set(base, L, C.COM, 1.0), s)  # stance COM 0.76 > threshold 0.5
    assert float(fired.y[R, C.FWD]) == pytest.approx(pulse, rel=1e-4)
    assert float(fired.charge_s[R]) == 0.0 and abs(float(fired.y[L, C.FWD])) < 1e-3
    back, _ = step(P, _set(base, L, C.COM, -1.0), s)
    assert float(back.y[R, C.BWD]) == pytest.approx(-pulse, rel=1e-4)
    assert abs(float(back.y[R, C.FWD])) < 1e-3
    below, _ = step(P, _set(base, L, C.COM, 0.3), s)  # 0.29 < threshold
    flat = _set(base, L, C.COM, 1.0).replace(charge_s=jnp.array([1e3, 0.4]))  # 0.4 s < 0.5 s
    empty, _ = step(P, flat, s)
    for st in (below, empty):
        assert abs(float(st.y[R, C.FWD])) < 1e-3 and abs(float(st.y[R, C.BWD])) < 1e-3
    stance_leg, _ = step(P, _set(_set(base, R, C.COM, 1.0), L, C.STR, 1.0), s)
    assert abs(float(stance_leg.y[L, C.FWD])) < 1e-3  # the stance network never fires


def test_reflex_recharges_only_while_the_foot_is_loaded():
    st = controller.init_state(jax.random.PRNGKey(0))
    s = sensors((200.0, 200.0), vx=0.8)  # COM_L → tanh(1.25·0.8) = 0.76 > 0.5
    fires = []
    for i in range(260):
        new, _ = step(P, st, s)
        if float(new.charge_s[R]) == 0.0 and float(st.charge_s[R]) > 0.0:
            fires.append(i)
        st = new
    gap_steps = float(P.recharge_s[0]) / body.TIMESTEP_S
    assert len(fires) >= 2 and fires[1] - fires[0] == pytest.approx(gap_steps, abs=3)  # ±15 ms
    air = sensors((400.0, 0.0), vx=0.8)  # right foot in the air: no recharge, no pulse
    st, _ = step(P, st.replace(charge_s=jnp.array([1e3, 0.0])), air)
    st, _ = run(st, air, 200)
    assert float(st.charge_s[R]) == 0.0


def test_backward_pulse_flexes_the_knee_briefly():
    st = _set(_set(controller.init_state(jax.random.PRNGKey(0)), R, C.STR, 1.0), L, C.COM, -1.0)
    s = sensors((400.0, 0.0))
    st, cmd = step(P, st, s)
    assert float(st.y[R, C.BWD]) < -0.5
    st, cmd = run(st, s, 4)
    assert float(cmd.v_desired_rad_s[R, 1]) > 1.0  # (m): knee flexes (+)
    assert float(cmd.max_torque_nm[R, 1]) > 10.0
    assert float(cmd.v_desired_rad_s[R, 0]) < -0.5  # (l): hip swings back
    st, cmd = run(st, s, 300)  # the pulse fades: the knee is passive again
    assert float(cmd.max_torque_nm[R, 1]) < 0.5


# --- knee -------------------------------------------------------------------------------------


def test_knee_is_unactuated_in_swing_and_held_straight_in_stance():
    st = controller.init_state(jax.random.PRNGKey(0))
    st, cmd = run(st, sensors((200.0, 200.0)), 20)
    for leg in (L, R):  # (h): loaded knees are driven straight (−) with real torque
        assert float(cmd.v_desired_rad_s[leg, 1]) < -3.0
        assert float(cmd.max_torque_nm[leg, 1]) > 30.0
    st, cmd = run(st, sensors((400.0, 0.0)), 40)  # right foot in the air for 0.2 s
    assert float(cmd.max_torque_nm[R, 1]) < 0.05
    assert abs(float(cmd.v_desired_rad_s[R, 1])) < 0.01
    assert float(cmd.max_torque_nm[L, 1]) > 50.0  # the stance knee carries the body


def test_stance_knee_wiring_leaves_a_loaded_swing_knee_passive_and_slows_extension():
    """controller.Wiring("stance", 1.0): (h) only in stance (winner-gated), extension at most
    1 rad/s per unit activation with the same torque; flexion (m) keeps its full speed."""
    w = controller.Wiring(knee_pressure="stance", knee_extend_rad_s=1.0)
    f = jax.jit(lambda p, st, s: controller.step(p, st, s, w))
    paper = controller.init_state(jax.random.PRNGKey(0))
    gated = paper
    for _ in range(20):  # both feet loaded; the left leg is in stance (init_state)
        paper, c_paper = step(P, paper, sensors((200.0, 200.0)))
        gated, c_gated = f(P, gated, sensors((200.0, 200.0)))
    assert float(c_paper.v_desired_rad_s[R, 1]) < -3.0  # paper: both knees driven straight
    assert abs(float(c_gated.v_desired_rad_s[R, 1])) < 0.05  # swing knee passive though loaded
    assert float(c_gated.max_torque_nm[R, 1]) < 0.5
    # the stance knee (stance-ness ≈ 0.9997): same torque, one tenth of the extension speed
    np.testing.assert_allclose(float(c_gated.max_torque_nm[L, 1]),
                               float(c_paper.max_torque_nm[L, 1]), rtol=1e-3)  # fmt: skip
    np.testing.assert_allclose(float(c_gated.v_desired_rad_s[L, 1]),
                               0.1 * float(c_paper.v_desired_rad_s[L, 1]), rtol=1e-3)  # fmt: skip
    # flexion: a backward pulse on the swing leg flexes its knee at the full 10 rad/s scale
    gated = gated.replace(y=gated.y.at[R, C.BWD].set(-3.0))
    _, c_gated = f(P, gated, sensors((400.0, 0.0)))  # right foot unloaded: no (h) either way
    _, c_paper = step(P, gated, sensors((400.0, 0.0)))
    assert float(c_gated.v_desired_rad_s[R, 1]) > 1.0
    np.testing.assert_allclose(float(c_gated.v_desired_rad_s[R, 1]),
                               float(c_paper.v_desired_rad_s[R, 1]), rtol=1e-4)  # fmt: skip


def test_push_off_deadzone_silences_a_small_com_and_shifts_a_large_one():
    """Wiring(push_off_deadzone=d): (j) reads COM − clip(COM, ±d); every other input stays."""
    d = 0.1
    w = controller.Wiring(push_off_deadzone=d)
    s = sensors(angles=[[0.0, 0.0, 0.04], [0.0, 0.0, -0.02]])
    st = controller.init_state(jax.random.PRNGKey(0))
    # COM output tanh(g·y), g = 1: within ±d on both legs, then well beyond it on both
    for y_com, within in (((0.05, -0.08), True), ((0.6, -0.9), False)):
        st = st.replace(y=st.y.at[:, C.COM].set(jnp.asarray(y_com)))
        a = controller.activations(P, st)
        com = np.asarray(a[:, C.COM])
        assert np.all(np.abs(com) < d) == within  # each case is the one it claims to be
        paper = np.asarray(controller._drive(P, st, a, s))
        dead = np.asarray(controller._drive(P, st, a, s, w))
        others = [i for i in range(C.N_PER_LEG) if i != C.AV]
        np.testing.assert_array_equal(dead[:, others], paper[:, others])
        beyond = com - np.clip(com, -d, d)
        w_j = float(P.w_ankle[1])
        np.testing.assert_allclose(dead[:, C.AV] - paper[:, C.AV], w_j * (beyond - com), atol=1e-6)
        if within:  # the ankle is a plain spring: −w_i · angle only
            np.testing.assert_allclose(dead[:, C.AV], float(P.w_ankle[0]) * np.array([0.04, -0.02]),
                                       rtol=1e-6)  # fmt: skip
        else:
            assert np.all(np.abs(beyond) > 0.3)  # the large case really reaches past d
    with pytest.raises(ValueError, match="push_off_deadzone"):
        controller.Wiring(push_off_deadzone=1.0).validate()


@pytest.mark.parametrize("field, neuron, joint", [("ankle_torque_nm", C.AV, 2),
                                                   ("hip_torque_nm", C.HT, 0)])  # fmt: skip
def test_torque_scale_moves_its_joints_cap_only(field, neuron, joint):
    """Wiring(ankle_torque_nm=T) / Wiring(hip_torque_nm=T): that joint's top torque is
    T·|activation| of its neuron (AV, HT) instead of 100·|a|; the other joints, and every
    desired velocity, stay as they were."""
    st = controller.init_state(jax.random.PRNGKey(0))
    st = st.replace(y=st.y.at[:, neuron].set(jnp.asarray([0.4, -1.5])))  # linear, saturated
    paper = controller.commands(P, st)
    strong = controller.commands(P, st, controller.Wiring(**{field: 250.0}))
    a = np.abs(np.tanh(np.asarray(P.gain[neuron]) * np.array([0.4, -1.5])))
    np.testing.assert_allclose(np.asarray(paper.max_torque_nm[:, joint]), 100 * a, rtol=1e-5)
    np.testing.assert_allclose(np.asarray(strong.max_torque_nm[:, joint]), 250 * a, rtol=1e-5)
    others = [j for j in range(3) if j != joint]
    np.testing.assert_array_equal(strong.max_torque_nm[:, others], paper.max_torque_nm[:, others])
    np.testing.assert_array_equal(strong.v_desired_rad_s, paper.v_desired_rad_s)
    for bad in (0.0, 1001.0):
        with pytest.raises(ValueError, match=field):
            controller.Wiring(**{field: bad}).validate()


def test_push_cap_flag_and_validator_share_one_range():
    """--push-max-n of walk.py & co. (cli.push_max_value) refuses what limits.check_push_max_n
    refuses: 0, over 10 kN, not finite, not a number."""
    import argparse

    from tangojax import cli, limits

    lo, hi = limits.PUSH_MAX_N
    assert cli.push_max_value("1000") == 1000.0 and cli.push_max_value(repr(hi)) == hi
    for bad in (repr(lo), repr(hi + 1), "-5"):
        with pytest.raises(argparse.ArgumentTypeError, match=r"must be a number in \(0, 10000\] N"):
            cli.push_max_value(bad)
        with pytest.raises(ValueError, match=r"\(0, 10000\] N"):
            limits.check_push_max_n(float(bad))
    for bad, why in (("inf", "is not finite"), ("nan", "is not finite"), ("lots", "not a number")):
        with pytest.raises(argparse.ArgumentTypeError, match=why):
            cli.push_max_value(bad)


def test_wiring_ranges_are_one_table_for_the_validator_and_the_flags():
    """limits.WIRING_RANGES decides for Wiring.validate and cli.wiring_value (walk.py & co.,
    tango.py) alike, at both ends of every range."""
    import argparse
    import dataclasses

    from tangojax import cli, limits

    assert limits.WIRING_RANGES["knee_extend_rad_s"][1] == C.V_SCALE_RAD_S[1]
    assert set(limits.WIRING_RANGES) <= {f.name for f in dataclasses.fields(controller.Wiring)}
    for name, (lo, hi, lo_open, hi_open) in limits.WIRING_RANGES.items():
        parse = cli.wiring_value(name)
        cases = ((lo, not lo_open), (hi, not hi_open), ((lo + hi) / 2, True), (hi + 1, False),
                 (lo - 1, False), (float("nan"), False))  # fmt: skip
        for v, good in cases:
            w = controller.Wiring(**{name: v})
            if good:
                assert parse(repr(v)) == v
                w.validate()
            else:
                why = limits.text(name) if v == v else "not finite"  # nan: its own message
                with pytest.raises(argparse.ArgumentTypeError, match=re.escape(why)):
                    parse(repr(v))
                with pytest.raises(ValueError, match=name):
                    w.validate()


def test_wiring_is_read_from_genome_metadata_and_validated():
    from tangojax import genome

    assert genome.wiring({}) == controller.PAPER == controller.Wiring("always", 10.0)
    meta = {"eval_knee_pressure": "stance", "eval_knee_extend_rad_s": 1.0}
    assert genome.wiring(meta) == controller.Wiring("stance", 1.0)
    assert genome.wiring(meta, knee_pressure="always", knee_extend_rad_s=None) == controller.Wiring(
        "always", 1.0
    )
    assert genome.hop_limit_s({}) == float("inf")
    assert genome.hop_limit_s({"eval_max_flight_s": 0.05}) == 0.05
    assert genome.hop_limit_s({"eval_max_flight_s": 0.05}, override=0.2) == 0.2
    settings = genome.walk_settings(meta, knee_pressure=None, max_flight_s=0.1)
    assert settings == {
        "wiring": controller.Wiring("stance", 1.0),
        "max_flight_s": 0.1,
        "push_point": "com",  # genome files from before --push-point
        "push_max_n": 250.0,  # … and from before --push-max-n
    }
    assert genome.walk_settings({"eval_push_max_n": 1000.0})["push_max_n"] == 1000.0
    assert genome.walk_settings({"eval_push_max_n": 1000.0}, push_max_n=250.0)["push_max_n"] == 250
    assert "push cap 1000 N" in genome.describe(genome.walk_settings({}, push_max_n=1000.0))
    assert "push cap" not in genome.describe(genome.walk_settings({}))
    with pytest.raises(ValueError, match="push_max_n"):
        genome.walk_settings({"eval_push_max_n": 0.0})
    assert genome.walk_settings({"eval_push_point": "hip"})["push_point"] == "hip"
    assert genome.walk_settings({"eval_push_point": "hip"}, push_point="com")["push_point"] == "com"
    assert "push at the hip" in genome.describe(genome.walk_settings({}, push_point="hip"))
    assert "push at" not in genome.describe(genome.walk_settings({}))
    with pytest.raises(ValueError, match="push_point"):
        genome.walk_settings({"eval_push_point": "toe"})
    dead = controller.Wiring(push_off_deadzone=0.1)
    assert genome.wiring({"eval_push_off_deadzone": 0.1}) == dead
    assert genome.wiring({"eval_ankle_torque_nm": 250.0}).ankle_torque_nm == 250.0
    assert "ankle torque 250 N·m" in genome.describe(
        genome.walk_settings({}, ankle_torque_nm=250.0)
    )
    assert genome.wiring({"eval_hip_torque_nm": 250.0}).hip_torque_nm == 250.0
    assert genome.wiring({}).hip_torque_nm == 100.0  # genome files from before the switch
    assert "hip torque 250 N·m" in genome.describe(genome.walk_settings({}, hip_torque_nm=250.0))
    assert genome.wiring(meta, push_off_deadzone=0.2).push_off_deadzone == 0.2
    for bad in ({"eval_knee_pressure": "swing"}, {"eval_knee_extend_rad_s": 0.0}):
        with pytest.raises(ValueError, match="knee_"):
            genome.wiring(bad)


def test_commands_are_in_body_joint_order_and_ankle_is_a_spring():
    st = controller.init_state(jax.random.PRNGKey(0))
    ang = [[0.0, 0.0, 0.05], [0.0, 0.0, -0.05]]  # ankle + = toes up
    st, cmd = run(st, sensors((200.0, 200.0), angles=ang), 10)
    v = np.asarray(cmd.v_desired_rad_s)
    tq = np.asarray(cmd.max_torque_nm)
    assert v.shape == tq.shape == (2, 3) and np.all(tq >= 0)
    assert v[L, 2] < 0 < v[R, 2]  # (i): −w·angle
    np.testing.assert_allclose(tq[:, 2], C.T_SCALE_NM[2] / C.V_SCALE_RAD_S[2] * np.abs(v[:, 2]))


# --- the hand-set genome on the nominal body ---------------------------------------------------


def _rollout(m, genes, push_n, n_steps):
    """n_steps of physics.step with the controller; push_n along +x on the torso, t ∈ [1, 2) s."""
    params = controller.from_genes(genes)
    d0 = mjx.forward(m, mjx.make_data(m))

    def f(carry, i):
        d, st = carry
        st, cmd = controller.step(params, st, physics.read_sensors(m, d))
        t = i * body.TIMESTEP_S
        xf = jnp.zeros((m.nbody, 6)).at[body.TORSO, 0].set(jnp.where((t >= 1) & (t < 2), push_n, 0))
        d, _ = physics.step(m, d, cmd.v_desired_rad_s, cmd.max_torque_nm, xf)
        return (d, st), (d.qpos, d.qvel, d.xpos[body.TORSO, 2], controller.stance(st))

    _, trace = jax.lax.scan(f, (d0, controller.init_state(jax.random.PRNGKey(0))),
                            jnp.arange(n_steps))  # fmt: skip
    return trace


@pytest.fixture(scope="module")
def rollout_fn():
    return jax.jit(_rollout, static_argnums=(3,))


def test_handset_stands_for_10_seconds(base_model, rollout_fn):
    qpos, qvel, hip_h, stance = (np.asarray(x) for x in
                                 rollout_fn(base_model, jnp.asarray(controller.handset()), 0.0,
                                            2000))  # fmt: skip
    stand = float(body.nominal().standing_hip_height_m())
    assert np.all(np.isfinite(qpos)) and np.all(np.isfinite(qvel))
    assert hip_h.min() > 0.85 * stand
    assert np.abs(qpos[:, 2]).max() < 0.5
    # it stands still on both feet: no step, no drift
    assert np.all(stance[:, L] > 0.5)
    assert abs(qpos[-1, 0]) < 0.05 and np.abs(qvel[-200:, 0]).max() < 0.05


@pytest.mark.parametrize("push_n", [15.0, -15.0])
def test_handset_absorbs_a_small_push_without_stepping(base_model, rollout_fn, push_n):
    qpos, _, hip_h, stance = (np.asarray(x) for x in
                              rollout_fn(base_model, jnp.asarray(controller.handset()), push_n,
                                         2000))  # fmt: skip
    assert hip_h.min() > 0.95 * float(body.nominal().standing_hip_height_m())
    assert np.abs(qpos[:, 2]).max() < 0.2 and np.all(stance[:, L] > 0.5)
