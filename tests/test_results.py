"""The shipped champion (results/champion.npz) still walks under the current code."""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from tangojax import genome, sim

CHAMPION = Path(__file__).resolve().parents[1] / "results" / "champion.npz"


def test_champion_walks_forward_and_backward_on_target_and_stands_unpushed():
    genes, meta = genome.load(str(CHAMPION))
    cfg = sim.SimConfig(seconds=6.0, **genome.walk_settings(meta))
    v = jnp.array([0.2, -0.2, 0.0], jnp.float32)  # the third walk is not pushed at all
    keys = jax.random.split(jax.random.PRNGKey(11), 3)
    sc = jax.vmap(sim.scenario)(jnp.repeat(jnp.asarray(genes)[None], 3, axis=0), keys, v)
    res, _ = jax.device_get(sim.make_batched_rollout(cfg)(sc))
    assert not res.fell.any(), res.seconds_walked  # up for the whole 6 s, all three
    np.testing.assert_allclose(res.mean_velocity_m_s[:2], [0.2, -0.2], rtol=0.3)  # within 30 %
    assert (res.steps_forward[0] >= 3) and (res.steps_backward[1] >= 3)  # it steps, not slides
    # and does not hop: under 2 % of the walk with both feet up (a hopper, A9: 30 % and more;
    # each flight is also capped at the genome's hop limit, or the walk would count as a fall)
    assert (res.flight_s < 0.02 * res.seconds_walked).all(), res.flight_s
    assert abs(res.mean_velocity_m_s[2]) < 0.02  # unpushed it stands: Fig. 4's valley
    assert abs(res.distance_m[2]) < 0.1
