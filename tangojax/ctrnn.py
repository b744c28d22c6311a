"""Continuous-time recurrent neurons of §3, equation (1), integrated with Euler's method.

    τ_i dy_i/dt = −y_i + Σ_j w_ji σ(g_j y_j) + I_i + Ω,   σ = tanh, no biases,
    Ω ~ U[−0.0001, 0.0001] drawn per neuron per update.

Time: the network advances ONE Euler update of NETWORK_DT = 0.2 network time units per physics
step of PHYSICS_DT_S = 5 ms, so one network time unit is NETWORK_TIME_UNIT_S = 25 ms and τ = 1
is a 25 ms time constant. τ must stay ≥ NETWORK_DT (τ = NETWORK_DT makes y follow its input in one
update; τ < NETWORK_DT / 2 would diverge).

All functions are pure, shape-polymorphic in leading axes only through `jax.vmap`, and jit-able.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from tangojax import body

NETWORK_DT = 0.2  # network time units per Euler update (§3)
PHYSICS_DT_S = body.TIMESTEP_S  # one update per physics step
NETWORK_TIME_UNIT_S = PHYSICS_DT_S / NETWORK_DT  # 0.025 s: τ = 1 ≙ 25 ms
NOISE_AMPLITUDE = 1e-4  # Ω ∈ [−NOISE_AMPLITUDE, NOISE_AMPLITUDE]


def activation(y: jax.Array, gain: jax.Array) -> jax.Array:
    """σ(g y) = tanh(g y), in (−1, 1)."""
    return jnp.tanh(gain * y)


def gated(a: jax.Array, inhibition: jax.Array) -> jax.Array:
    """Inhibitory gating of Fig. 2: push activation `a` toward zero regardless of its sign.

    `inhibition` is clipped to [0, 1]; 0 leaves `a` unchanged, 1 silences it. A subtractive
    inhibition would instead push a negative activation further from zero.
    """
    return a * (1.0 - jnp.clip(inhibition, 0.0, 1.0))


def leaky_step(
    y: jax.Array, drive: jax.Array, tau: jax.Array, dt: float = NETWORK_DT, noise=0.0
) -> jax.Array:
    """One Euler update of τ dy/dt = −y + drive + Ω, with `drive` = synaptic + external input."""
    return y + (dt / tau) * (-y + drive + noise)


def euler_step(
    y: jax.Array,
    external: jax.Array,
    tau: jax.Array,
    gain: jax.Array,
    weights: jax.Array,
    dt: float = NETWORK_DT,
    noise=0.0,
) -> jax.Array:
    """One Euler update of equation (1) for N neurons.

    y, external (I), tau, gain: (N,); weights: (N, N) with `weights[j, i]` the connection from
    neuron j to neuron i; noise: Ω, (N,) or scalar, already drawn by the caller (`draw_noise`).
    """
    synaptic = activation(y, gain) @ weights  # Σ_j σ(g_j y_j) w_ji
    return leaky_step(y, synaptic + external, tau, dt, noise)


def draw_noise(key: jax.Array, shape) -> jax.Array:
    """Ω for one update: independent U[−NOISE_AMPLITUDE, NOISE_AMPLITUDE] per neuron."""
    return jax.random.uniform(key, shape, minval=-NOISE_AMPLITUDE, maxval=NOISE_AMPLITUDE)
