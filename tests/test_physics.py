"""physics.py: the §4 sensors' signs and loads, the Fig. 2 actuator law and the implicit servo."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

from tangojax import body, physics


def test_sensor_signs(base_model):
    m = base_model
    d = mjx.make_data(m)
    q = np.zeros(9, np.float32)
    q[2] = 0.2  # torso pitched forward
    q[3] = 0.3  # left hip flexed
    v = np.zeros(9, np.float32)
    v[2], v[0] = 0.5, 0.25
    d = jax.jit(mjx.forward)(m, d.replace(qpos=jnp.asarray(q), qvel=jnp.asarray(v)))
    s = jax.jit(physics.read_sensors)(m, d)
    assert float(s.pitch_rad) == pytest.approx(0.2) and float(s.pitch_rate_rad_s) == pytest.approx(
        0.5
    )
    assert float(s.torso_vel_x_m_s) == pytest.approx(0.25)
    # pitch forward moves the torso's top forward (+x) and the legs back; hip flexion moves the
    # left knee forward of the right one, by L·(sin(0.3 − 0.2) + sin(0.2))
    assert float(d.geom_xpos[2, 0]) > 0 and float(d.xpos[6, 0]) < 0
    L = float(body.nominal().leg_length_m)
    gap = float(d.xpos[3, 0] - d.xpos[6, 0])
    assert gap == pytest.approx(L * (np.sin(0.1) + np.sin(0.2)), rel=1e-4)
    assert float(s.hip_height_m) == pytest.approx(
        float(body.nominal().standing_hip_height_m()), abs=1e-5
    )


def test_foot_pressure_loaded_vs_lifted(base_model, roll_fn):
    m = base_model
    weight = float(body.nominal().total_mass_kg()) * 9.81
    # unactuated, the body stands for ~0.3 s before it topples: read the feet at 0.1 s
    zeros = jnp.zeros((100, 6))  # one length for every call: one compile
    d, (_, _, ff) = roll_fn(m, mjx.make_data(m), zeros)
    ff = np.asarray(ff)
    assert ff[20].sum() == pytest.approx(weight, rel=0.15)
    assert abs(ff[20, 0] - ff[20, 1]) < 0.05 * weight  # symmetric stance
    lifted = mjx.make_data(m).replace(qpos=jnp.zeros(9).at[1].set(0.2))
    _, (_, _, ff2) = roll_fn(m, lifted, zeros)
    np.testing.assert_allclose(np.asarray(ff2)[:20], 0.0, atol=1e-6)  # still falling
    # left foot lifted by flexing its hip and knee: only the right foot is loaded
    q = jnp.zeros(9).at[3].set(0.4).at[4].set(0.8)
    _, (_, _, ff3) = roll_fn(m, mjx.make_data(m).replace(qpos=q), zeros)
    ff3 = np.asarray(ff3)[2]
    assert ff3[0] == 0.0 and ff3[1] > 0.5 * weight


def test_actuator_clips_at_max_torque(base_model):
    m = base_model
    qvel = jnp.zeros(9)
    v_des = jnp.array([[10.0, -10.0, 0.001], [0.0, 1.0, -1.0]])
    cap = jnp.array([[5.0, 7.0, 100.0], [3.0, 0.0, 2.0]])
    tau = np.asarray(physics.actuator_torque(m, qvel, v_des, cap)).reshape(2, 3)
    assert tau[0, 0] == pytest.approx(5.0) and tau[0, 1] == pytest.approx(-7.0)
    assert tau[0, 2] == pytest.approx(physics.SERVO_GAIN_NMS[2] * 0.001, rel=1e-5)  # servo law
    assert tau[1, 0] == 0.0 and tau[1, 1] == 0.0  # zero velocity error; zero cap
    assert tau[1, 2] == pytest.approx(-2.0)
    # "If torque was not specified it became the magnitude of the desired velocity"
    tau2 = physics.actuator_torque(m, qvel, v_des, jnp.abs(v_des))
    assert np.all(np.abs(np.asarray(tau2)) <= np.abs(np.asarray(v_des)).ravel() + 1e-6)


def test_implicit_servo_step(base_model):
    """`physics.step`: saturated joints get exactly ±cap; unsaturated ones track v_desired."""
    m = base_model
    d = mjx.make_data(m).replace(qpos=jnp.zeros(9).at[1].set(0.3))  # in the air: no contacts
    v_des = jnp.array([[2.0, 0.5, -3.0], [-1.0, 0.0, 1.0]])
    cap = jnp.array([[5.0, 200.0, 1000.0], [1000.0, 0.0, 1000.0]])

    @jax.jit
    def run(d):
        def f(d, _):
            d, tau = physics.step(m, d, v_des, cap)
            return d, (tau, d.qvel)

        return jax.lax.scan(f, d, None, length=40)[1]

    tau, qvel = (np.asarray(a) for a in run(d))
    assert np.all(np.isfinite(qvel)) and np.abs(qvel).max() < 20
    assert tau[0, 0] == pytest.approx(5.0)  # hip_l saturated from rest: exactly the cap
    assert np.all(tau[:, 4] == 0.0)  # zero cap: passive knee, no torque at all
    vel = qvel[-1, 3:9]
    for j in (2, 3, 5):  # free-swinging ankle/hip with a high cap reach their target speed
        assert vel[j] == pytest.approx(float(v_des.reshape(6)[j]), abs=0.25)
