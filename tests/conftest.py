"""Shared, session-scoped fixtures: MJX compiles take 10–30 s on CPU, so build things once."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402
import pytest  # noqa: E402
from mujoco import mjx  # noqa: E402

from tangojax import body, physics  # noqa: E402


@pytest.fixture(scope="session")
def base_model():
    return body.base_model()


def _roll(m, d, ctrl_seq):
    def f(d, u):
        d = mjx.step(m, d.replace(ctrl=u))
        return d, (d.qpos, d.qvel, physics.foot_forces(m, d))

    return jax.lax.scan(f, d, ctrl_seq)


@pytest.fixture(scope="session")
def roll_fn():
    """jit(roll(model, data, ctrl_seq (T, 6))) -> (data, (qpos, qvel, foot forces) per step)."""
    return jax.jit(_roll)
