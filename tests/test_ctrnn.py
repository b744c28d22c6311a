"""CTRNN of equation (1): an Euler step by hand, batches, 100 steps against numpy, noise, gates."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tangojax import body, ctrnn


def test_time_scale_is_one_update_per_physics_step():
    assert ctrnn.NETWORK_DT == 0.2
    assert ctrnn.PHYSICS_DT_S == body.TIMESTEP_S == 0.005
    assert ctrnn.NETWORK_TIME_UNIT_S == pytest.approx(0.025)  # τ = 1 ≙ 25 ms
    # τ = 40 network units ≙ 1 s: 200 updates (1 s of physics) decay y by ≈ e^−1
    y = jnp.ones(1)
    for _ in range(200):
        y = ctrnn.euler_step(y, jnp.zeros(1), jnp.full(1, 40.0), jnp.ones(1), jnp.zeros((1, 1)))
    assert float(y[0]) == pytest.approx(np.exp(-1.0), rel=0.01)


def test_euler_step_matches_equation_1_by_hand():
    y = jnp.array([0.5, -1.0])
    external = jnp.array([0.2, 0.1])
    tau = jnp.array([1.0, 2.0])
    gain = jnp.array([1.0, 0.5])
    weights = jnp.array([[0.0, 2.0], [-1.0, 0.5]])  # weights[j, i]: j → i
    noise = jnp.array([1e-4, -1e-4])
    # σ = (tanh 0.5, tanh −0.5) = (0.46211716, −0.46211716)
    # neuron 0: Σ_j w_j0 σ_j = −1·(−0.46211716) = 0.46211716
    #   y0' = 0.5 + 0.2/1 · (−0.5 + 0.46211716 + 0.2 + 1e−4) = 0.53244343
    # neuron 1: Σ_j w_j1 σ_j = 2·0.46211716 + 0.5·(−0.46211716) = 0.69317574
    #   y1' = −1 + 0.2/2 · (1.0 + 0.69317574 + 0.1 − 1e−4) = −0.82069243
    out = ctrnn.euler_step(y, external, tau, gain, weights, 0.2, noise)
    np.testing.assert_allclose(np.asarray(out), [0.53244343, -0.82069243], atol=1e-6)
    # weights are read as [from, to]: the transpose gives a different answer
    out_t = ctrnn.euler_step(y, external, tau, gain, weights.T, 0.2, noise)
    assert not np.allclose(np.asarray(out_t), np.asarray(out), atol=1e-3)


def _random_net(key, n):
    k = jax.random.split(key, 5)
    return (
        jax.random.normal(k[0], (n,)),
        jax.random.normal(k[1], (n,)),
        jax.random.uniform(k[2], (n,), minval=0.2, maxval=5.0),
        jax.random.uniform(k[3], (n,), minval=0.2, maxval=5.0),
        jax.random.uniform(k[4], (n, n), minval=-5.0, maxval=5.0),
    )


def test_vmap_over_a_batch_equals_one_at_a_time():
    keys = jax.random.split(jax.random.PRNGKey(0), 8)
    nets = jax.vmap(lambda k: _random_net(k, 6))(keys)
    noise = jax.vmap(lambda k: ctrnn.draw_noise(k, (6,)))(keys)
    batched = jax.jit(jax.vmap(ctrnn.euler_step, in_axes=(0, 0, 0, 0, 0, None, 0)))(
        *nets, 0.2, noise
    )
    for b in range(8):
        one = ctrnn.euler_step(*(x[b] for x in nets), 0.2, noise[b])
        np.testing.assert_allclose(np.asarray(batched[b]), np.asarray(one), atol=1e-6)


def test_100_steps_match_a_numpy_loop():
    y0, external, tau, gain, weights = (np.asarray(x, np.float64) for x in
                                        _random_net(jax.random.PRNGKey(3), 5))  # fmt: skip
    noise = np.asarray(ctrnn.draw_noise(jax.random.PRNGKey(4), (100, 5)), np.float64)

    def scan_step(y, om):
        return ctrnn.euler_step(y, external, tau, gain, weights, ctrnn.NETWORK_DT, om), y

    y_jax, _ = jax.jit(lambda y: jax.lax.scan(scan_step, y, noise))(jnp.asarray(y0, jnp.float32))
    y = y0.copy()
    for t in range(100):
        drive = -y + np.tanh(gain * y) @ weights + external + noise[t]
        y = y + 0.2 / tau * drive
    np.testing.assert_allclose(np.asarray(y_jax), y, atol=1e-4)
    assert np.abs(y - y0).max() > 0.1  # the net actually moved


def test_noise_is_uniform_within_bound():
    om = np.asarray(ctrnn.draw_noise(jax.random.PRNGKey(1), (20000,)))
    assert np.abs(om).max() <= ctrnn.NOISE_AMPLITUDE == 1e-4
    assert om.min() < -0.98e-4 and om.max() > 0.98e-4  # spans the range
    assert abs(om.mean()) < 2e-6 and om.std() == pytest.approx(1e-4 / np.sqrt(3), rel=0.03)
    other = ctrnn.draw_noise(jax.random.PRNGKey(2), (20000,))
    assert not np.allclose(om, np.asarray(other))


def test_gating_pushes_toward_zero_from_either_sign():
    a = jnp.array([0.8, -0.8])
    np.testing.assert_allclose(np.asarray(ctrnn.gated(a, 0.0)), [0.8, -0.8])
    np.testing.assert_allclose(np.asarray(ctrnn.gated(a, 0.75)), [0.2, -0.2], atol=1e-7)
    np.testing.assert_allclose(np.asarray(ctrnn.gated(a, 1.0)), [0.0, 0.0])
    np.testing.assert_allclose(np.asarray(ctrnn.gated(a, 3.0)), [0.0, 0.0])  # clipped to [0, 1]
    np.testing.assert_allclose(np.asarray(ctrnn.gated(a, -1.0)), [0.8, -0.8])
