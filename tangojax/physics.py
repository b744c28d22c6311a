"""One physics step of the biped with the Fig. 2 actuators, and the §4 sensors read after it.

The model comes from `body.apply` (or `body.base_model`); leg axis (left, right), joint axis
(hip, knee, ankle), with the sign conventions of `tangojax.body`'s docstring.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from mujoco import mjx
from mujoco.mjx._src import support as mjx_support

from tangojax.body import FOOT_GEOMS, TORSO

# velocity-servo gain k per joint (hip, knee, ankle) × 2 legs, N·m per rad/s (see `step`)
SERVO_GAIN_NMS = np.array([50.0, 50.0, 30.0] * 2, np.float32)


@struct.dataclass
class Sensors:
    """What the controller of §4 reads; leg axis (left, right), joint axis (hip, knee, ankle)."""

    pitch_rad: jax.Array  # () torso pitch, + = leaning forward (gyroscope angle)
    pitch_rate_rad_s: jax.Array  # () gyroscope rate
    joint_angle_rad: jax.Array  # (2, 3) sign conventions in the module docstring
    joint_vel_rad_s: jax.Array  # (2, 3)
    foot_force_n: jax.Array  # (2,) normal contact force under each foot (foot pressure)
    torso_vel_x_m_s: jax.Array  # () horizontal velocity of the hip, + = forward
    hip_height_m: jax.Array  # () height of the hip joint above the floor
    hip_acc_z_m_s2: jax.Array  # () vertical acceleration of the hip


def foot_forces(model: mjx.Model, data: mjx.Data) -> jax.Array:
    """(2,) normal contact force (N) under the left and right foot."""
    con = data._impl.contact
    ncon = con.geom.shape[0]
    if ncon == 0:
        return jnp.zeros(2)
    # efc addresses are static numpy in MJX, so loop over the (few) contact slots at trace time
    normal = jnp.stack([mjx_support.contact_force(model, data, i)[0] for i in range(ncon)])
    owner = jnp.stack([jnp.any(con.geom == g, axis=1) for g in FOOT_GEOMS])  # (2, ncon)
    return owner.astype(normal.dtype) @ normal


def read_sensors(model: mjx.Model, data: mjx.Data) -> Sensors:
    """Sensors from `mjx.Data` after a step (pure)."""
    q, v = data.qpos, data.qvel
    return Sensors(
        pitch_rad=q[2],
        pitch_rate_rad_s=v[2],
        joint_angle_rad=q[3:9].reshape(2, 3),
        joint_vel_rad_s=v[3:9].reshape(2, 3),
        foot_force_n=foot_forces(model, data),
        torso_vel_x_m_s=v[0],
        hip_height_m=data.xpos[TORSO, 2],
        hip_acc_z_m_s2=data.qacc[1],
    )


def actuator_torque(
    model: mjx.Model, qvel: jax.Array, v_desired: jax.Array, max_torque: jax.Array
) -> jax.Array:
    """Fig. 2 actuators: torque = clip(k·(v_desired − v), −max, +max) per joint, (6,) → ctrl.

    `v_desired` (rad/s) and `max_torque` (N·m, the cap's magnitude is used) are (2, 3) or (6,).
    This is the explicit law at the current velocity; `step` applies it implicitly.
    """
    del model
    tau = SERVO_GAIN_NMS * (jnp.reshape(v_desired, (6,)) - qvel[3:9])
    cap = jnp.abs(jnp.reshape(max_torque, (6,)))
    return jnp.clip(tau, -cap, cap)


def step(
    model: mjx.Model,
    data: mjx.Data,
    v_desired: jax.Array,
    max_torque: jax.Array,
    xfrc_applied: jax.Array | None = None,
) -> tuple[mjx.Data, jax.Array]:
    """One physics step with the Fig. 2 actuators; returns (data, applied joint torque (6,) N·m).

    The paper's ODE motors reach a desired velocity with a force cap. An explicit servo with the
    gains needed for that would be unstable at a 5 ms step for light feet, so where the cap is not
    reached, −k·v goes into the joint damping that MuJoCo's Euler integrator treats implicitly
    (τ = k·(v_desired − v_next), stable for any k) and k·v_desired into the motor; where the cap is
    reached the motor gives ±cap and no servo damping (a saturated motor is a constant torque).
    The implicit servo can pass the cap in a step where a contact impulse moves v_next more than
    the explicit test foresaw (tests/test_sim.py: up to ~50 N·m, on a few % of the steps).
    """
    v_des = jnp.reshape(v_desired, (6,))
    cap = jnp.abs(jnp.reshape(max_torque, (6,)))
    explicit = SERVO_GAIN_NMS * (v_des - data.qvel[3:9])
    saturated = jnp.abs(explicit) >= cap
    ctrl = jnp.where(saturated, jnp.sign(explicit) * cap, SERVO_GAIN_NMS * v_des)
    damping = jnp.asarray(model.dof_damping).at[3:9].add(jnp.where(saturated, 0.0, SERVO_GAIN_NMS))
    m = model.replace(dof_damping=damping)
    d = data.replace(ctrl=ctrl)
    if xfrc_applied is not None:
        d = d.replace(xfrc_applied=xfrc_applied)
    d = mjx.step(m, d)
    torque = jnp.where(saturated, ctrl, SERVO_GAIN_NMS * (v_des - d.qvel[3:9]))
    return d, torque
