"""The two-network leg controller of §4 and §4.1 (Fig. 2), as pure functions over pytrees.

Each leg runs an identical CTRNN (the same genes). A network reads the other leg's COM and winner
neurons (Fig. 2: "transparent ones are references"). Per-leg neurons, with the paper's letters
(docs/controller.md has every connection, gene and interpretation):

  WIN  winner: bistable winner-take-all on foot contact; stance ⇔ WIN high (fixed weights)
  COM  centre-of-mass estimate from pitch, pitch rate, hip angle, torso velocity        (c)
  SH   stance hip: pitch, pitch rate; inhibited unless stance                          (a)(b)
  WH   swing hip: own hip angle, other leg's COM; inhibited in stance                  (f)(g)
  HV   desired hip velocity (motor) from SH, WH, FWD, BWD                              (a)(f)(l)
  HT   maximum hip torque from the hip velocity error                                  (e)
  KV   knee velocity (and torque): own foot pressure straightens, BWD flexes           (h)(m)
  AV   ankle velocity (and torque): −ankle angle (damped spring), own COM (push-off)   (i)(j)
  FWD, BWD  stepping pulses; DEC, STR set their decay and strength from the other COM  (k)(l)

Time: one Euler update (ctrnn.NETWORK_DT = 0.2) per 5 ms physics step, so τ = 1 ≙ 25 ms.
Inhibition is multiplicative (ctrnn.gated): it pushes an activation toward zero from either sign.
Actuators (Fig. 2) take a desired velocity and a maximum torque; where the paper gives no torque
(knee, ankle) the maximum torque is the magnitude of the desired velocity's activation.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from tangojax import ctrnn, limits
from tangojax.physics import Sensors

# --- Neurons (per leg; the state is (2 legs, N_PER_LEG)) ---------------------------------------
WIN, COM, SH, WH, HV, HT, KV, AV, FWD, BWD, DEC, STR = range(12)
N_PER_LEG = 12
NUM_NEURONS = 2 * N_PER_LEG
NEURON_NAMES = ("WIN", "COM", "SH", "WH", "HV", "HT", "KV", "AV", "FWD", "BWD", "DEC", "STR")
EVOLVED = (COM, SH, WH, HV, HT, KV, AV, FWD, BWD, DEC, STR)  # neurons with τ and g genes

# --- Fixed winner-take-all circuit --------------------------------------------------------------
# y_k' = −y_k + WTA_SELF σ(y_k) − WTA_CROSS σ(y_o) + WTA_INPUT (c_k − c_o), c = tanh(F / F_c).
# Bistable at y ≈ ±4; a network leaves stance only when c_own − c_other < −0.54, i.e. when its foot
# carries < ~10 N while the other is loaded. Double support or flight keeps the roles (hysteresis).
WTA_SELF = 2.0
WTA_CROSS = 2.0
WTA_INPUT = 4.0
WTA_TAU = 0.5  # 12.5 ms: roles swap ~25 ms after the stance foot unloads
WTA_Y0 = 4.0  # initial |y_WIN|: the left leg starts in stance
CONTACT_FORCE_N = 20.0  # foot contact c = tanh(F / CONTACT_FORCE_N)
LOADED = 0.5  # c above this: the foot is on the ground (recharges its reflex)

# --- Sensor and output scales -------------------------------------------------------------------
FORCE_REF_N = 400.0  # foot pressure input = F / FORCE_REF_N (≈ 1 under the nominal body weight)
# Desired velocity (rad/s) and maximum torque (N·m) per unit activation, joint order hip/knee/ankle.
# physics.step's servo gains (50/50/30 N·m·s/rad) turn ≥ 2–3 rad/s of velocity error into more than
# 100 N·m, so a loaded joint mostly gives ±cap = T·|activation| and the ankle is a spring of
# T·g·|w_i| N·m/rad. 5 rad/s at the hip keeps the passive knee from whipping when a leg swings.
V_SCALE_RAD_S = (5.0, 10.0, 10.0)
T_SCALE_NM = (100.0, 100.0, 100.0)
PULSE_STATE = 1.0  # stepping pulse: y_FWD ← +PULSE_STATE |σ_STR|, y_BWD ← −PULSE_STATE |σ_STR|
PULSE_TAU_SPAN = 4.0  # pulse τ = τ_FWD/BWD · (1 + PULSE_TAU_SPAN |σ_DEC|): more DEC, slower decay
CHARGE_MAX_S = 1e3  # recharge counter saturates here (init_state starts fully charged)


@dataclasses.dataclass(frozen=True)
class Wiring:
    """Static variants of the wiring (hashable; changing them recompiles). The defaults
    are Fig. 2 as read first; results/EVOLUTION.md (session 3) has the measurements behind the
    others."""

    # (h) foot pressure → knee straightening: "always" (every leg), or "stance" (gated by the winner
    # like (b)/(g): a swing leg's knee stays passive even on a loaded foot, so a reflex can lift it)
    knee_pressure: str = "always"
    # top knee EXTENSION speed per unit activation (rad/s); flexion (m) keeps V_SCALE_RAD_S[1].
    # Below 10, a knee that lands bent resists the load instead of snapping straight under it,
    # which launched the body off the ground.
    knee_extend_rad_s: float = V_SCALE_RAD_S[1]
    # (j) push-off reads the own COM output beyond ±d only, COM − clip(COM, −d, d). The paper's
    # 0 drives the ankle from the smallest COM signal; the slow lean of a body standing still
    # then feeds the ankle, which tips it further (results/EVOLUTION.md, sessions 5 and 7).
    push_off_deadzone: float = 0.0
    # the ankle motor's top torque per unit activation (N·m; the paper gives none). Torque is
    # also the ankle's spring (T·g·|w_i| N·m/rad), so a genome evolved at one scale walks
    # differently at another. Carrying 110 % of its mass, G4's ankle peaks at 95.7 N·m (session 9).
    ankle_torque_nm: float = T_SCALE_NM[2]
    # the hip motor's top torque per unit activation of HT (N·m): torque = T·|activation of HT|
    # (e). Its speed comes from HV, so T caps how hard the stance hip can hold the torso and the
    # swing hip can throw the leg, not where either aims.
    hip_torque_nm: float = T_SCALE_NM[0]

    def validate(self) -> None:
        """Raise ValueError naming the offending field."""
        if self.knee_pressure not in ("always", "stance"):
            raise ValueError(
                f"knee_pressure must be 'always' or 'stance', got {self.knee_pressure!r}"
            )
        for name in limits.WIRING_RANGES:
            v = getattr(self, name)
            if not limits.ok(name, v):
                raise ValueError(f"{name} must be in {limits.text(name)}, got {v!r}")


PAPER = Wiring()

# --- Genes: each a value in [0, 1] mapped linearly (or log-linearly) onto [lo, hi] --------------
# (field, size, lo, hi, log, hand-set value(s) in physical units); rows follow ControllerParams.
GENE_TABLE = (
    # τ of COM, SH, WH, HV, HT, KV, AV, FWD, BWD, DEC, STR (network time units; 0.2 = one update)
    ("tau", 11, 0.2, 20.0, True, (1.0, 0.2, 0.2, 0.2, 0.2, 1.0, 0.2, 1.0, 1.0, 1.0, 1.0)),
    ("gain", 11, 0.2, 5.0, True, (1.0,) * 11),  # g of the same neurons
    ("w_com", 4, -5.0, 5.0, False, (2.5, 0.25, -2.5, 1.25)),  # (c) pitch, rate, hip angle, v_x
    ("w_stance_hip", 2, -5.0, 5.0, False, (-5.0, -0.3)),  # (a) pitch, pitch rate → SH
    ("w_swing_hip", 2, -5.0, 5.0, False, (-1.5, 0.75)),  # (f) own hip angle, other COM → WH
    ("w_hip_vel", 4, -5.0, 5.0, False, (1.0, 1.0, 1.0, 1.0)),  # SH, WH, FWD (l), BWD (l) → HV
    ("w_hip_torque", 1, -5.0, 5.0, False, (0.2,)),  # (e) hip velocity error (rad/s) → HT
    ("w_knee", 2, -5.0, 5.0, False, (-2.0, -3.0)),  # (h) foot pressure, (m) BWD → KV
    ("w_ankle", 2, -5.0, 5.0, False, (-5.0, -0.5)),  # (i) ankle angle, (j) own COM → AV
    ("w_decay", 1, -5.0, 5.0, False, (2.0,)),  # (k) other COM → DEC
    ("w_strength", 1, -5.0, 5.0, False, (2.0,)),  # (k) other COM → STR
    ("reflex_threshold", 2, 0.05, 1.0, False, (0.5, 0.5)),  # (k) other COM above / below −
    ("recharge_s", 1, 0.1, 2.0, False, (0.5,)),  # (k) foot contact time to recharge (s)
)
NUM_GENES = sum(row[1] for row in GENE_TABLE)  # 44


@struct.dataclass
class ControllerParams:
    """Phenotype of one genome; every leaf a jax array, so populations vmap over axis 0."""

    tau: jax.Array  # (N_PER_LEG,) network time units; WIN's fixed entry filled in
    gain: jax.Array  # (N_PER_LEG,)
    w_com: jax.Array  # (4,)
    w_stance_hip: jax.Array  # (2,)
    w_swing_hip: jax.Array  # (2,)
    w_hip_vel: jax.Array  # (4,)
    w_hip_torque: jax.Array  # (1,)
    w_knee: jax.Array  # (2,)
    w_ankle: jax.Array  # (2,)
    w_decay: jax.Array  # (1,)
    w_strength: jax.Array  # (1,)
    reflex_threshold: jax.Array  # (2,)
    recharge_s: jax.Array  # (1,)


@struct.dataclass
class ControllerState:
    y: jax.Array  # (2, N_PER_LEG) neuron states, leg axis (left, right)
    charge_s: jax.Array  # (2,) recharge counter: foot contact time since the last pulse (s)
    key: jax.Array  # PRNG key for Ω


@struct.dataclass
class Commands:
    """Inputs of physics.step / physics.actuator_torque, (leg L/R, joint hip/knee/ankle)."""

    v_desired_rad_s: jax.Array  # (2, 3)
    max_torque_nm: jax.Array  # (2, 3), ≥ 0


def gene_to_value(g, lo, hi, log):
    """A gene in [0, 1] onto [lo, hi], linearly or log-linearly (numpy or jnp, any shape)."""
    return lo * (hi / lo) ** g if log else lo + g * (hi - lo)


def value_to_gene(v, lo, hi, log):
    """Inverse of `gene_to_value` (numpy; not clipped)."""
    return np.log(v / lo) / np.log(hi / lo) if log else (v - lo) / (hi - lo)


def from_genes(genes: jax.Array) -> ControllerParams:
    """Map NUM_GENES genes in [0, 1] (clipped) to parameters; jit- and vmap-able."""
    g = jnp.clip(jnp.asarray(genes, jnp.float32), 0.0, 1.0)
    values, i = [], 0
    for _, size, lo, hi, log, _ in GENE_TABLE:
        values.append(gene_to_value(g[i : i + size], lo, hi, log))
        i += size
    evolved = jnp.array(EVOLVED)
    values[0] = jnp.full(N_PER_LEG, WTA_TAU, jnp.float32).at[evolved].set(values[0])
    values[1] = jnp.ones(N_PER_LEG, jnp.float32).at[evolved].set(values[1])
    return ControllerParams(*values)


def to_genes(values) -> np.ndarray:
    """Inverse of from_genes: per-row physical values (GENE_TABLE order) → genes in [0, 1]."""
    out = []
    for (_, size, lo, hi, log, _), v in zip(GENE_TABLE, values, strict=True):
        v = np.asarray(v, np.float64).reshape(size)
        out.append(value_to_gene(v, lo, hi, log))
    return np.clip(np.concatenate(out), 0.0, 1.0).astype(np.float32)


def handset() -> np.ndarray:
    """The hand-set genome (GENE_TABLE's last column); docs/controller.md explains each value."""
    return to_genes([row[5] for row in GENE_TABLE])


def init_state(key: jax.Array) -> ControllerState:
    """Rest state: left leg in stance, both feet charged (a push can trigger a step at once)."""
    y = jnp.zeros((2, N_PER_LEG), jnp.float32).at[:, WIN].set(jnp.array([WTA_Y0, -WTA_Y0]))
    return ControllerState(y=y, charge_s=jnp.full(2, CHARGE_MAX_S, jnp.float32), key=key)


def stance(state: ControllerState) -> jax.Array:
    """(2,) stance-ness in [0, 1] from the winner neurons (1 = stance, 0 = swing)."""
    return 0.5 * (1.0 + jnp.tanh(state.y[:, WIN]))


def activations(params: ControllerParams, state: ControllerState) -> jax.Array:
    """(2, N_PER_LEG) outputs σ(g y); SH and WH gated by the winner (b)(g)."""
    a = ctrnn.activation(state.y, params.gain)
    s = stance(state)
    a = a.at[:, SH].set(ctrnn.gated(a[:, SH], 1.0 - s))  # (b) inhibited unless stance
    return a.at[:, WH].set(ctrnn.gated(a[:, WH], s))  # (g) inhibited in stance


def commands(params: ControllerParams, state: ControllerState, wiring: Wiring = PAPER) -> Commands:
    """Actuator commands read from the motor neurons HV/HT, KV, AV of `state`."""
    a = activations(params, state)
    velocity = a[:, jnp.array([HV, KV, AV])]
    torque = jnp.abs(a[:, jnp.array([HT, KV, AV])])  # hip from (e); knee, ankle = |velocity|
    v = jnp.asarray(V_SCALE_RAD_S) * velocity
    if wiring.knee_extend_rad_s != V_SCALE_RAD_S[1]:  # knee + = flexed: extension is v < 0
        knee = v[:, 1]
        v = v.at[:, 1].set(jnp.where(knee < 0, velocity[:, 1] * wiring.knee_extend_rad_s, knee))
    t_scale = jnp.asarray((wiring.hip_torque_nm, T_SCALE_NM[1], wiring.ankle_torque_nm),
                          jnp.float32)  # fmt: skip
    return Commands(v_desired_rad_s=v, max_torque_nm=t_scale * torque)


def _drive(
    p: ControllerParams, state: ControllerState, a: jax.Array, s: Sensors, wiring: Wiring = PAPER
) -> jax.Array:
    """(2, N_PER_LEG) synaptic + external input of every neuron (the bracket of equation 1)."""
    o = a[::-1]  # the other leg's outputs
    hip, hip_vel, ankle = s.joint_angle_rad[:, 0], s.joint_vel_rad_s[:, 0], s.joint_angle_rad[:, 2]
    contact = jnp.tanh(jnp.maximum(s.foot_force_n, 0.0) / CONTACT_FORCE_N)
    two = lambda x: jnp.broadcast_to(x, (2,))  # noqa: E731  body-wide sensors, one per network
    pitch, rate, vx = two(s.pitch_rad), two(s.pitch_rate_rad_s), two(s.torso_vel_x_m_s)
    win = jnp.tanh(state.y[:, WIN])
    w = p.w_hip_vel
    pressure = s.foot_force_n / FORCE_REF_N
    if wiring.knee_pressure == "stance":
        pressure = pressure * stance(state)
    push_com = a[:, COM]
    if wiring.push_off_deadzone > 0:  # static: the paper's wiring is traced unchanged
        d = wiring.push_off_deadzone
        push_com = push_com - jnp.clip(push_com, -d, d)
    rows = [
        WTA_SELF * win - WTA_CROSS * win[::-1] + WTA_INPUT * (contact - contact[::-1]),  # WIN
        p.w_com @ jnp.stack([pitch, rate, hip, vx]),  # COM (c)
        p.w_stance_hip[0] * pitch + p.w_stance_hip[1] * rate,  # SH (a)
        p.w_swing_hip[0] * hip + p.w_swing_hip[1] * o[:, COM],  # WH (f)
        w[0] * a[:, SH] + w[1] * a[:, WH] + w[2] * a[:, FWD] + w[3] * a[:, BWD],  # HV (l)
        p.w_hip_torque[0] * (hip_vel - V_SCALE_RAD_S[0] * a[:, HV]),  # HT (e)
        p.w_knee[0] * pressure + p.w_knee[1] * a[:, BWD],  # KV (h)(m)
        p.w_ankle[0] * ankle + p.w_ankle[1] * push_com,  # AV (i)(j)
        jnp.zeros(2),  # FWD: set by the reflex, then decays
        jnp.zeros(2),  # BWD
        p.w_decay[0] * o[:, COM],  # DEC (k)
        p.w_strength[0] * o[:, COM],  # STR (k)
    ]
    return jnp.stack(rows, axis=1)


def step(
    params: ControllerParams, state: ControllerState, sensors: Sensors, wiring: Wiring = PAPER
) -> tuple[ControllerState, Commands]:
    """One network update per physics step: all neurons update from the previous outputs, then
    the reflex may set FWD/BWD, and the commands are read from the new state. `wiring` is
    static (a Python value, not traced)."""
    p = params
    a = activations(p, state)
    # "The greater the magnitude of the rate the slower the decay of the pulse over time."
    slow = 1.0 + PULSE_TAU_SPAN * jnp.abs(a[:, DEC])
    tau = jnp.broadcast_to(p.tau, (2, N_PER_LEG))
    tau = tau.at[:, FWD].multiply(slow).at[:, BWD].multiply(slow)
    key, sub = jax.random.split(state.key)
    noise = ctrnn.draw_noise(sub, (2, N_PER_LEG))
    y = ctrnn.leaky_step(
        state.y, _drive(p, state, a, sensors, wiring), tau, ctrnn.NETWORK_DT, noise
    )

    # Stepping reflex (k): a charged swing foot fires when the stance leg's COM passes a threshold;
    # the pulse starts at the strength neuron's magnitude, + forward, − backward.
    com_other = a[::-1, COM]
    ready = (state.charge_s >= p.recharge_s[0]) & (stance(state) < 0.5)
    fwd = ready & (com_other > p.reflex_threshold[0])
    bwd = ready & (com_other < -p.reflex_threshold[1]) & ~fwd
    pulse = PULSE_STATE * jnp.abs(a[:, STR])
    y = y.at[:, FWD].set(jnp.where(fwd, pulse, y[:, FWD]))
    y = y.at[:, BWD].set(jnp.where(bwd, -pulse, y[:, BWD]))
    loaded = jnp.tanh(jnp.maximum(sensors.foot_force_n, 0.0) / CONTACT_FORCE_N) > LOADED
    charge = state.charge_s + jnp.where(loaded, ctrnn.PHYSICS_DT_S, 0.0)
    charge = jnp.where(fwd | bwd, 0.0, jnp.minimum(charge, CHARGE_MAX_S))

    new = ControllerState(y=y, charge_s=charge, key=key)
    return new, commands(p, new, wiring)
