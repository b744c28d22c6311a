"""Equation (2) and the population evaluation: one compile, NaN isolation, worse-of-two, mean."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tangojax import body, fitness, genome, sim, trials

CFG = fitness.EvalConfig(trials=2, episode_seconds=0.3)


def result(**kw):
    base = dict(seconds_walked=10.0, fell=False, diverged=False, mean_torque_nm=1.0,
                mean_abs_hip_acc_z_m_s2=0.5, mean_abs_pitch_rad=0.25,
                mean_abs_pitch_from_push_lean_rad=0.125, mean_push_force_n=3.0,
                torque_integral_nms=0.0, torque_by_joint_nms=[0.0] * 6, torque_cap_integral_nms=0.0,
                mean_torque_cap_nm=2.0, mechanical_work_j=0.0, steps_forward=0.0,
                steps_backward=0.0, distance_m=0.0, mean_velocity_m_s=0.0, body_mass_kg=40.0,
                load_kg=0.0, hip_height_m=0.5, reflex_fires=[0.0, 0.0], flight_s=0.0)  # fmt: skip
    base.update(kw)
    return sim.Result(**{k: jnp.asarray(v) for k, v in base.items()})


def test_equation_2_on_known_inputs():
    f = float(fitness.fitness_from_result(result(), "si"))
    assert f == pytest.approx(10.0 / 2.0 / 1.5 / 1.25 / 4.0)
    w = 40.0 * 9.81  # body units: p / (m g h), z / g, f / (m g)
    f = float(fitness.fitness_from_result(result()))
    expected = 10.0 / (1 + 1.0 / (w * 0.5)) / (1 + 0.5 / 9.81) / 1.25 / (1 + 3.0 / w)
    assert f == pytest.approx(expected)
    assert float(fitness.fitness_from_result(result(), "unloaded")) == pytest.approx(expected)
    # carrying 80 kg of the 120: "body" measures p and f against 120 kg, "unloaded" against the
    # body's own 40 kg, as if unloaded
    loaded = result(body_mass_kg=120.0, load_kg=80.0)
    assert float(fitness.fitness_from_result(loaded, "unloaded")) == pytest.approx(expected)
    w3 = 3 * w
    expected = 10.0 / (1 + 1.0 / (w3 * 0.5)) / (1 + 0.5 / 9.81) / 1.25 / (1 + 3.0 / w3)
    assert float(fitness.fitness_from_result(loaded)) == pytest.approx(expected)
    with pytest.raises(ValueError, match="units"):
        fitness.fitness_from_result(result(), "furlongs")
    with pytest.raises(ValueError, match="fitness_units"):
        fitness.make_evaluate(fitness.EvalConfig(fitness_units="furlongs"))
    # p of the motors' cap: 2 N·m here instead of the applied 1
    expected = 10.0 / (1 + 2.0 / (w * 0.5)) / (1 + 0.5 / 9.81) / 1.25 / (1 + 3.0 / w)
    assert float(fitness.fitness_from_result(result(), torque="cap")) == pytest.approx(expected)
    assert fitness.fitness_terms(result(), "si", "cap")[1] == 2.0
    with pytest.raises(ValueError, match="torque"):
        fitness.fitness_from_result(result(), torque="peak")
    with pytest.raises(ValueError, match="torque_measure"):
        fitness.make_evaluate(fitness.EvalConfig(torque_measure="peak"))
    assert float(fitness.fitness_from_result(result(seconds_walked=0.0))) == 0.0
    assert float(fitness.fitness_from_result(result(diverged=True))) == 0.0
    assert float(fitness.fitness_from_result(result(mean_torque_nm=float("nan")))) == 0.0


@pytest.fixture(scope="module")
def evaluate():
    return fitness.make_evaluate(CFG)


def population(n=3, seed=0):
    rng = np.random.default_rng(seed)
    g = np.tile(genome.handset(), (n, 1))
    g[1:] = np.clip(g[1:] + rng.uniform(-0.1, 0.1, g[1:].shape), 0, 1)
    return jnp.asarray(g, jnp.float32)


def test_population_evaluation(evaluate):
    genomes = population()
    fit, res = evaluate(jax.random.PRNGKey(0), genomes)
    assert fit.shape == (3,) and res.seconds_walked.shape == (3, CFG.trials, 2)
    per_dir = np.asarray(fitness.fitness_from_result(res, CFG.fitness_units))
    np.testing.assert_allclose(np.asarray(fit), per_dir.min(axis=2).mean(axis=1), rtol=1e-6)
    # forward trials are pushed forward, backward ones backward; all individuals meet the same
    sc = trials.scenarios(jax.random.PRNGKey(0), genomes, CFG)
    v = np.asarray(sc.target_velocity_m_s).reshape(3, CFG.trials, 2)
    assert np.all(v[..., 0] > 0) and np.all(v[..., 1] < 0)
    assert np.all(np.abs(v) >= CFG.min_speed_m_s) and np.all(np.abs(v) <= CFG.max_speed_m_s)
    np.testing.assert_array_equal(v[0], v[2])


def test_nan_individual_gets_zero_and_others_are_bit_identical(evaluate):
    genomes = population()
    clean, _ = evaluate(jax.random.PRNGKey(1), genomes)
    dirty, res = evaluate(jax.random.PRNGKey(1), genomes.at[1, 0].set(jnp.nan))
    assert float(dirty[1]) == 0.0 and bool(np.all(res.diverged[1]))
    np.testing.assert_array_equal(np.asarray(dirty)[[0, 2]], np.asarray(clean)[[0, 2]])


def test_evaluation_compiles_once(evaluate):
    evaluate(jax.random.PRNGKey(2), population(seed=1))
    n = evaluate._cache_size()
    evaluate(jax.random.PRNGKey(3), population(seed=2))
    assert evaluate._cache_size() == n == 1


def test_forward_and_backward_combine_as_configured():
    per_dir = jnp.array([[[1.0, 3.0], [4.0, 2.0]]])  # (individual, trial, fwd/bwd)
    for how, want in (("worse", 1.5), ("mean", 2.5), ("forward", 2.5), ("backward", 2.5)):
        assert float(fitness.combine_directions(per_dir, how).mean()) == want, how
    assert fitness.combine_directions(per_dir, "backward").tolist() == [[3.0, 2.0]]
    with pytest.raises(ValueError, match="direction_score"):
        fitness.make_evaluate(fitness.EvalConfig(direction_score="best"))


def test_standing_trials_are_unpushed_and_the_rest_keep_their_draws():
    genomes = population()

    def targets(cfg):  # (individual, trial, direction) m/s
        sc = trials.scenarios(jax.random.PRNGKey(4), genomes, cfg)
        return np.asarray(sc.target_velocity_m_s).reshape(3, cfg.trials, 2)

    cfg = fitness.EvalConfig(trials=3, standing_trials=1)
    v, v0 = targets(cfg), targets(fitness.EvalConfig(trials=3))
    assert np.all(v[:, 0] == 0.0) and np.all(np.abs(v[:, 1:]) >= cfg.min_speed_m_s)
    np.testing.assert_array_equal(v[:, 1:], v0[:, 1:])
    with pytest.raises(ValueError, match="standing_trials"):
        fitness.make_evaluate(fitness.EvalConfig(trials=2, standing_trials=3))


def test_training_noise_reaches_every_walk_and_leaves_the_draws_alone():
    """--internal-noise / --external-noise: every scenario carries the level, and the speeds and
    walk keys are those of a noiseless evaluation (common random numbers across levels)."""
    genomes = population()
    cfg = fitness.EvalConfig(trials=4, internal_noise=0.1, external_noise=0.05)
    sc = trials.scenarios(jax.random.PRNGKey(4), genomes, cfg)
    sc0 = trials.scenarios(jax.random.PRNGKey(4), genomes, fitness.EvalConfig(trials=4))
    np.testing.assert_allclose(sc.internal_noise, np.full(3 * 4 * 2, 0.1), rtol=1e-6)
    np.testing.assert_allclose(sc.external_noise, np.full(3 * 4 * 2, 0.05), rtol=1e-6)
    assert np.all(np.asarray(sc0.internal_noise) == 0.0)
    assert np.all(np.asarray(sc0.external_noise) == 0.0)
    np.testing.assert_array_equal(sc.target_velocity_m_s, sc0.target_velocity_m_s)
    np.testing.assert_array_equal(jax.random.key_data(sc.key), jax.random.key_data(sc0.key))
    for name, bad in (("internal_noise", 0.6), ("external_noise", -0.1),
                      ("internal_noise", float("nan"))):  # fmt: skip
        with pytest.raises(ValueError, match=f"^{name} must be a fraction in \\[0, 0.5\\]"):
            fitness.EvalConfig(**{name: bad}).validate()


def test_training_loads_are_a_shared_fraction_of_each_body_and_leave_speeds_alone():
    genomes = population()
    cfg = fitness.EvalConfig(trials=4, max_load_pct=50.0)
    sc = trials.scenarios(jax.random.PRNGKey(4), genomes, cfg)
    sc0 = trials.scenarios(jax.random.PRNGKey(4), genomes, fitness.EvalConfig(trials=4))
    np.testing.assert_array_equal(sc.target_velocity_m_s, sc0.target_velocity_m_s)
    assert np.all(np.asarray(sc0.load_kg) == 0.0)
    mass = lambda g: float(body.from_genes(g[: body.NUM_GENES]).total_mass_kg())  # noqa: E731
    mass_kg = np.array([mass(g) for g in genomes])
    assert np.ptp(mass_kg) > 1.0  # the bodies differ, so a shared kg load would not pass below
    frac = np.asarray(sc.load_kg).reshape(3, 4, 2) / mass_kg[:, None, None]
    np.testing.assert_allclose(frac, np.broadcast_to(frac[:1, :, :1], frac.shape), rtol=1e-5)
    assert np.all((frac >= 0) & (frac <= 0.5)) and np.ptp(frac[0, :, 0]) > 0.05  # one per trial
    one = jax.tree.map(lambda a: a[3], sc)  # individual 0, trial 1, backward

    @jax.jit  # eager MJX model building takes ~15 s on CPU; compiled, under 1 s
    def masses_kg(model, s):
        m, params, _ = sim.make_body(model, s, s.key, noise=False)
        return params.total_mass_kg(), m.body_mass.sum()

    want_kg = mass_kg[0] * (1 + frac[0, 1, 1])
    params_kg, model_kg = masses_kg(body.base_model(), one)
    assert float(params_kg) == pytest.approx(want_kg, rel=1e-5)
    assert float(model_kg) == pytest.approx(want_kg, rel=1e-4)  # in the MJX model
    with pytest.raises(ValueError, match="max_load_pct"):
        fitness.make_evaluate(fitness.EvalConfig(max_load_pct=-1.0))


def test_heavy_trials_carry_the_full_load_and_the_other_trials_keep_their_draws():
    genomes = population()

    def loads(cfg):  # (individual, trial, direction) kg, and the targets (m/s)
        sc = trials.scenarios(jax.random.PRNGKey(4), genomes, cfg)
        shape = (3, cfg.trials, 2)
        return np.asarray(sc.load_kg).reshape(shape), np.asarray(sc.target_velocity_m_s)

    base = fitness.EvalConfig(trials=5, standing_trials=1, max_load_pct=200.0)
    cfg = fitness.EvalConfig(trials=5, standing_trials=1, max_load_pct=200.0, heavy_trials=2)
    (kg, v), (kg0, v0) = loads(cfg), loads(base)
    mass_kg = np.asarray(jax.vmap(sim.body_mass_kg)(genomes.astype(jnp.float32)))
    np.testing.assert_allclose(kg[:, 3:], 2.0 * mass_kg[:, None, None] * np.ones((3, 2, 2)),
                               rtol=1e-6)  # fmt: skip
    np.testing.assert_array_equal(kg[:, :3], kg0[:, :3])  # the drawn ones, as without heavy
    assert np.all(kg0[:, 3:] < 2.0 * mass_kg[:, None, None])  # which the draws did not reach
    np.testing.assert_array_equal(v, v0)  # pushed as before: the speeds do not move
    assert np.all(np.abs(v.reshape(3, 5, 2)[:, 3:]) >= cfg.min_speed_m_s)
    with pytest.raises(ValueError, match="heavy_trials must be in"):
        fitness.make_evaluate(fitness.EvalConfig(trials=3, standing_trials=2, heavy_trials=2,
                                                 max_load_pct=200.0))  # fmt: skip
    with pytest.raises(ValueError, match="heavy_trials needs max_load_pct"):
        fitness.make_evaluate(fitness.EvalConfig(trials=3, heavy_trials=1))
    # champion selection keeps the share, and at least one heaviest trial
    sel = fitness.select_config(cfg, 10)
    assert (sel.trials, sel.standing_trials, sel.heavy_trials) == (10, 2, 4)
    sel = fitness.select_config(dataclasses.replace(cfg, trials=20), 4)
    assert (sel.standing_trials, sel.heavy_trials) == (0, 1)
    sel = fitness.select_config(fitness.EvalConfig(trials=2, standing_trials=1, heavy_trials=1,
                                                   max_load_pct=50.0), 3)  # fmt: skip
    assert (sel.standing_trials, sel.heavy_trials) == (2, 1)  # rounding 1.5 + 1.5 kept to 3
    sel.validate()


def test_heavy_seconds_lengthen_only_the_heavy_trials():
    genomes = population(n=1)
    cfg = fitness.EvalConfig(trials=2, episode_seconds=0.2, max_load_pct=50.0, heavy_trials=1,
                             heavy_seconds=0.4)  # fmt: skip
    dur = np.asarray(trials.scenarios(jax.random.PRNGKey(4), genomes, cfg).duration_s)
    np.testing.assert_allclose(dur, [0.2, 0.2, 0.4, 0.4])  # (trial, direction) of the one genome
    assert cfg.longest_seconds() == 0.4 and cfg.sim_config().n_steps == round(0.4 / 0.005)
    _, res = fitness.make_evaluate(cfg)(jax.random.PRNGKey(4), genomes)
    # it stands through both (the hand-set genome stands for 0.3 s in CFG's trials)
    np.testing.assert_allclose(np.asarray(res.seconds_walked)[0], [[0.2, 0.2], [0.4, 0.4]],
                               atol=1e-6)  # fmt: skip
    with pytest.raises(ValueError, match="heavy_seconds needs heavy_trials"):
        fitness.make_evaluate(fitness.EvalConfig(heavy_seconds=30.0))
    with pytest.raises(ValueError, match="heavy_seconds must be"):
        fitness.make_evaluate(dataclasses.replace(cfg, heavy_seconds=-1.0))


def test_heavy_load_pct_loads_only_the_heavy_trials_and_the_draws_stay():
    """A staircase step (session 49): heavy trials at 170 % while the others draw U[0, 200] %."""
    genomes = population()
    mass_kg = np.asarray(jax.vmap(sim.body_mass_kg)(genomes.astype(jnp.float32)))

    def kg(cfg):  # (individual, trial, direction)
        sc = trials.scenarios(jax.random.PRNGKey(4), genomes, cfg)
        return np.asarray(sc.load_kg).reshape(3, cfg.trials, 2)

    full = fitness.EvalConfig(trials=5, standing_trials=1, max_load_pct=200.0, heavy_trials=2)
    step = dataclasses.replace(full, heavy_load_pct=170.0)
    assert step.heavy_pct() == 170.0 and full.heavy_pct() == 200.0
    np.testing.assert_allclose(kg(step)[:, 3:], 1.7 * mass_kg[:, None, None] * np.ones((3, 2, 2)),
                               rtol=1e-6)  # fmt: skip
    np.testing.assert_array_equal(kg(step)[:, :3], kg(full)[:, :3])  # the draws do not move
    # they scale with max_load_pct alone (U[0, 1] times it, one key), not with the heavy load
    half = dataclasses.replace(step, max_load_pct=100.0)
    np.testing.assert_allclose(kg(step)[:, :3], 2.0 * kg(half)[:, :3], rtol=1e-6)
    np.testing.assert_allclose(kg(half)[:, 3:], kg(step)[:, 3:], rtol=1e-6)
    assert fitness.select_config(step, 10).heavy_pct() == 170.0  # selection walks the same step
    with pytest.raises(ValueError, match="heavy_load_pct needs heavy_trials"):
        fitness.make_evaluate(fitness.EvalConfig(max_load_pct=200.0, heavy_load_pct=170.0))
    with pytest.raises(ValueError, match="heavy_load_pct must be"):
        fitness.make_evaluate(dataclasses.replace(step, heavy_load_pct=-1.0))


def test_heavy_trials_can_be_scored_forward_at_their_own_speed():
    cfg = fitness.EvalConfig(trials=3, standing_trials=1, max_load_pct=200.0, heavy_trials=1,
                             heavy_direction_score="forward", heavy_speed_m_s=0.25)  # fmt: skip
    v = np.asarray(trials.scenarios(jax.random.PRNGKey(4), population(), cfg)
                   .target_velocity_m_s).reshape(3, 3, 2)  # fmt: skip
    v0 = np.asarray(trials.scenarios(jax.random.PRNGKey(4), population(), fitness.EvalConfig(
        trials=3, standing_trials=1)).target_velocity_m_s).reshape(3, 3, 2)  # fmt: skip
    np.testing.assert_array_equal(v[:, 2], np.broadcast_to([0.25, -0.25], (3, 2)))
    np.testing.assert_array_equal(v[:, :2], v0[:, :2])
    # one genome; the heavy trial's backward walk falls at 2 s: scored forward, it does not count
    walked = np.array([10.0, 10.0, 10.0, 6.0, 10.0, 2.0], np.float32)  # (trial, direction)
    flat = jax.tree.map(lambda a: jnp.broadcast_to(a, (6,) + a.shape), result())
    flat = flat.replace(seconds_walked=jnp.asarray(walked))
    fit, _ = fitness._reduce(flat, 1, cfg)
    f = lambda t: float(fitness.fitness_from_result(result(seconds_walked=t)))  # noqa: E731
    assert float(fit[0]) == pytest.approx((f(10.0) + f(6.0) + f(10.0)) / 3, rel=1e-6)
    worse, _ = fitness._reduce(flat, 1, dataclasses.replace(cfg, heavy_direction_score=""))
    assert float(worse[0]) == pytest.approx((f(10.0) + f(6.0) + f(2.0)) / 3, rel=1e-6)
    with pytest.raises(ValueError, match="heavy_direction_score must be one of"):
        fitness.make_evaluate(dataclasses.replace(cfg, heavy_direction_score="up"))
    with pytest.raises(ValueError, match="heavy_speed_m_s needs heavy_trials"):
        fitness.make_evaluate(fitness.EvalConfig(heavy_speed_m_s=0.25))


def test_fast_trials_can_be_scored_by_the_mean_of_their_two_walks():
    cfg = fitness.EvalConfig(trials=3, standing_trials=1, fast_trials=1, fast_speed_m_s=0.3,
                             fast_direction_score="mean")  # fmt: skip
    # one genome: standing 10/10 s, the fast trial 10 s forward but 2 s backward, the drawn
    # trial 6 s forward, 10 s backward; only the fast trial is scored by the mean
    walked = np.array([10.0, 10.0, 10.0, 2.0, 6.0, 10.0], np.float32)  # (trial, direction)
    flat = jax.tree.map(lambda a: jnp.broadcast_to(a, (6,) + a.shape), result())
    flat = flat.replace(seconds_walked=jnp.asarray(walked))
    f = lambda t: float(fitness.fitness_from_result(result(seconds_walked=t)))  # noqa: E731
    fit, _ = fitness._reduce(flat, 1, cfg)
    assert float(fit[0]) == pytest.approx((f(10.0) + (f(10.0) + f(2.0)) / 2 + f(6.0)) / 3,
                                          rel=1e-6)  # fmt: skip
    worse, _ = fitness._reduce(flat, 1, dataclasses.replace(cfg, fast_direction_score=""))
    assert float(worse[0]) == pytest.approx((f(10.0) + f(2.0) + f(6.0)) / 3, rel=1e-6)
    assert fitness.select_config(cfg, 2).fast_direction_score == "mean"
    with pytest.raises(ValueError, match="fast_direction_score must be one of"):
        fitness.make_evaluate(dataclasses.replace(cfg, fast_direction_score="up"))
    with pytest.raises(ValueError, match="fast_direction_score needs fast_trials"):
        fitness.make_evaluate(fitness.EvalConfig(fast_direction_score="mean"))


def test_heavy_weight_weighs_only_the_heavy_trials_in_the_mean():
    cfg = fitness.EvalConfig(trials=4, standing_trials=1, max_load_pct=200.0, heavy_trials=2,
                             heavy_weight=3.0)  # fmt: skip
    # one genome: trials walk 10, 8, 6 and 4 s (both directions alike)
    walked = np.repeat(np.float32([10.0, 8.0, 6.0, 4.0]), 2)
    flat = jax.tree.map(lambda a: jnp.broadcast_to(a, (8,) + a.shape), result())
    flat = flat.replace(seconds_walked=jnp.asarray(walked))
    f = lambda t: float(fitness.fitness_from_result(result(seconds_walked=t)))  # noqa: E731
    fit, _ = fitness._reduce(flat, 1, cfg)
    want = (f(10.0) + f(8.0) + 3 * f(6.0) + 3 * f(4.0)) / 8
    assert float(fit[0]) == pytest.approx(want, rel=1e-6)
    plain, _ = fitness._reduce(flat, 1, dataclasses.replace(cfg, heavy_weight=1.0))
    assert float(plain[0]) == pytest.approx((f(10.0) + f(8.0) + f(6.0) + f(4.0)) / 4, rel=1e-6)
    assert fitness.select_config(cfg, 2).heavy_weight == 3.0  # selection weighs them alike
    with pytest.raises(ValueError, match="heavy_weight must be a finite value > 0"):
        fitness.make_evaluate(dataclasses.replace(cfg, heavy_weight=0.0))
    with pytest.raises(ValueError, match="heavy_weight needs heavy_trials"):
        fitness.make_evaluate(fitness.EvalConfig(heavy_weight=2.0))


def test_fast_weight_weighs_only_the_fast_trials_beside_the_heavy_ones():
    cfg = fitness.EvalConfig(trials=4, standing_trials=1, fast_trials=1, fast_weight=2.0,
                             max_load_pct=200.0, heavy_trials=1, heavy_weight=3.0)  # fmt: skip
    # trials: standing 10 s, fast 8 s, drawn 6 s, heavy 4 s (both directions alike)
    walked = np.repeat(np.float32([10.0, 8.0, 6.0, 4.0]), 2)
    flat = jax.tree.map(lambda a: jnp.broadcast_to(a, (8,) + a.shape), result())
    flat = flat.replace(seconds_walked=jnp.asarray(walked))
    f = lambda t: float(fitness.fitness_from_result(result(seconds_walked=t)))  # noqa: E731
    fit, _ = fitness._reduce(flat, 1, cfg)
    want = (f(10.0) + 2 * f(8.0) + f(6.0) + 3 * f(4.0)) / 7
    assert float(fit[0]) == pytest.approx(want, rel=1e-6)
    only_fast, _ = fitness._reduce(flat, 1, dataclasses.replace(cfg, heavy_weight=1.0))
    want = (f(10.0) + 2 * f(8.0) + f(6.0) + f(4.0)) / 5  # the static branch runs for it alone
    assert float(only_fast[0]) == pytest.approx(want, rel=1e-6)
    assert fitness.select_config(cfg, 2).fast_weight == 2.0
    with pytest.raises(ValueError, match="fast_weight must be a finite value > 0"):
        fitness.make_evaluate(dataclasses.replace(cfg, fast_weight=float("inf")))
    with pytest.raises(ValueError, match="fast_weight needs fast_trials"):
        fitness.make_evaluate(fitness.EvalConfig(fast_weight=2.0))


def test_fast_trials_are_pushed_to_their_speed_unloaded_and_kept_by_selection():
    cfg = fitness.EvalConfig(trials=5, standing_trials=1, fast_trials=2, max_speed_m_s=0.35,
                             max_load_pct=200.0, heavy_trials=1)  # fmt: skip
    sc = trials.scenarios(jax.random.PRNGKey(4), population(), cfg)
    v = np.asarray(sc.target_velocity_m_s).reshape(3, 5, 2)
    load = np.asarray(sc.load_kg).reshape(3, 5, 2)
    np.testing.assert_array_equal(v[:, 0], 0.0)  # standing
    np.testing.assert_array_equal(v[:, 1:3], np.broadcast_to(np.float32([0.35, -0.35]), (3, 2, 2)))
    assert np.all(np.abs(v[:, 3]) < 0.35) and np.all(np.abs(v[:, 3]) >= 0.1)  # drawn
    np.testing.assert_array_equal(load[:, 1:3], 0.0)  # the fast ones walk unloaded
    mass = np.asarray(jax.vmap(sim.body_mass_kg)(population()))
    np.testing.assert_allclose(load[:, 4], np.broadcast_to(2.0 * mass[:, None], (3, 2)), rtol=1e-6)
    assert np.all(load[:, 3] > 0) and np.all(load[:, 0] > 0)  # drawn loads elsewhere
    own = trials.scenarios(jax.random.PRNGKey(4), population(),
                                  dataclasses.replace(cfg, fast_speed_m_s=0.3))  # fmt: skip
    np.testing.assert_array_equal(
        np.asarray(own.target_velocity_m_s).reshape(3, 5, 2)[:, 1:3],
        np.broadcast_to(np.float32([0.3, -0.3]), (3, 2, 2)))  # fmt: skip
    sel = fitness.select_config(cfg, 2)  # 1 standing (0.4 rounds to 0), 1 heavy, 1 fast at least
    assert (sel.standing_trials, sel.heavy_trials, sel.fast_trials) == (0, 1, 1)
    assert fitness.select_config(dataclasses.replace(cfg, fast_trials=0), 10).fast_trials == 0
    with pytest.raises(ValueError, match="fast_trials must be in"):
        fitness.make_evaluate(dataclasses.replace(cfg, fast_trials=4))
    with pytest.raises(ValueError, match="fast_speed_m_s needs fast_trials"):
        fitness.make_evaluate(fitness.EvalConfig(fast_speed_m_s=0.3))


def test_fast_trials_spread_from_the_min_speed_to_the_fast_speed():
    cfg = fitness.EvalConfig(trials=6, standing_trials=1, fast_trials=3, fast_speed_m_s=0.3,
                             fast_min_speed_m_s=0.2, max_speed_m_s=0.35)  # fmt: skip
    sc = trials.scenarios(jax.random.PRNGKey(4), population(), cfg)
    v = np.asarray(sc.target_velocity_m_s).reshape(3, 6, 2)
    want = np.float32([[0.2, -0.2], [0.25, -0.25], [0.3, -0.3]])
    np.testing.assert_allclose(v[:, 1:4], np.broadcast_to(want, (3, 3, 2)), rtol=1e-6)
    assert np.all(np.abs(v[:, 4:]) < 0.35) and np.all(np.abs(v[:, 4:]) >= 0.1)  # drawn
    np.testing.assert_array_equal(v[:, 0], 0.0)
    # the drawn and standing trials are those of the same config without the spread
    flat = np.asarray(
        trials.scenarios(
            jax.random.PRNGKey(4), population(), dataclasses.replace(cfg, fast_min_speed_m_s=0.0)
        ).target_velocity_m_s
    )
    flat = flat.reshape(3, 6, 2)
    np.testing.assert_array_equal(flat[:, 1:4], np.broadcast_to(np.float32([0.3, -0.3]), (3, 3, 2)))
    np.testing.assert_array_equal(flat[:, [0, 4, 5]], v[:, [0, 4, 5]])
    # selection keeps the spread; one fast trial walks at the fast speed
    assert fitness.select_config(cfg, 12).fast_min_speed_m_s == 0.2
    one = fitness.select_config(cfg, 2)
    assert one.fast_trials == 1
    np.testing.assert_allclose(np.asarray(trials.fast_speeds_m_s(one))[one.standing_trials], 0.3)
    with pytest.raises(ValueError, match="fast_min_speed_m_s must be in"):
        fitness.make_evaluate(dataclasses.replace(cfg, fast_min_speed_m_s=0.31))
    with pytest.raises(ValueError, match="fast_min_speed_m_s needs fast_trials"):
        fitness.make_evaluate(fitness.EvalConfig(fast_min_speed_m_s=0.1))


def test_by_duration_sorts_the_walks_and_puts_the_results_back():
    cfg = fitness.EvalConfig(trials=3, episode_seconds=0.2, max_load_pct=50.0, heavy_trials=1,
                             heavy_seconds=0.5)  # fmt: skip
    sc = trials.scenarios(jax.random.PRNGKey(4), population(), cfg)
    seen = []

    def walks(s):  # stands in for the rollout: one number per walk, from its own scenario
        seen.append(np.asarray(s.duration_s))
        return s.load_kg * 10.0 + s.duration_s

    out = fitness.by_duration(walks)(sc)
    np.testing.assert_array_equal(out, np.asarray(sc.load_kg) * 10.0 + np.asarray(sc.duration_s))
    assert np.all(np.diff(seen[0]) >= 0) and seen[0][-1] == np.float32(0.5)  # long ones last
    # 2 devices: each half (one device's slice) sorted, with half of the long walks
    out2 = fitness.by_duration(walks, devices=2)(sc)
    np.testing.assert_array_equal(out2, out)
    halves = seen[1].reshape(2, -1)
    assert np.all(np.diff(halves, axis=1) >= 0)
    long = int((seen[0] == np.float32(0.5)).sum())
    assert long > 0 and (halves == np.float32(0.5)).sum(1).tolist() == [long // 2] * 2


def test_bad_config_is_refused():
    with pytest.raises(ValueError, match="trials"):
        fitness.make_evaluate(fitness.EvalConfig(trials=0))
    with pytest.raises(ValueError, match="episode_seconds"):
        fitness.make_evaluate(fitness.EvalConfig(episode_seconds=0))


def test_select_fn_scores_candidates_on_fixed_trials_in_the_same_batch(evaluate):
    # one call walks the generation (training trials of `key`) and the candidates (the trials
    # of one fixed key from the seed); each part equals its own evaluation
    select_fn = fitness.make_select_fn(CFG, CFG.trials, seed=7)
    genomes, cands = population(seed=3), population(seed=4)  # n = 3: evaluate compiled once
    fixed = jax.random.fold_in(jax.random.PRNGKey(7), fitness.SELECT_STREAM)
    fit, scores = select_fn(jax.random.PRNGKey(5), genomes, cands)
    # (in another batch XLA rounds float32 a little differently: ~1e-5 after 0.3 s here)
    np.testing.assert_allclose(fit, evaluate(jax.random.PRNGKey(5), genomes)[0], rtol=1e-4)
    np.testing.assert_allclose(scores, evaluate(fixed, cands)[0], rtol=1e-4)
    other = np.asarray(evaluate(jax.random.PRNGKey(5), cands)[0])  # the training trials
    assert np.max(np.abs(other / np.asarray(scores) - 1)) > 1e-3
    _, again = select_fn(jax.random.PRNGKey(6), genomes, cands[::-1])  # another generation
    np.testing.assert_array_equal(np.asarray(again), np.asarray(scores)[::-1])
    assert np.all(np.asarray(scores) > 0)  # they stand for 0.3 s
    # its own trial count, the unpushed share of them kept
    sel = fitness.select_config(fitness.EvalConfig(trials=20, standing_trials=3), 40)
    assert (sel.trials, sel.standing_trials) == (40, 6)


def test_torque_measure_reaches_the_population_score_and_the_selection():
    """--torque-measure cap: every trial's p is the motors' cap (2 N·m in `result()`), not the
    applied 1 N·m, so the same walks score lower; the champion's selection keeps the measure."""
    cfg = fitness.EvalConfig(trials=2, torque_measure="cap")
    walked = np.float32([10.0, 10.0, 8.0, 9.0])  # (trial, direction)
    flat = jax.tree.map(lambda a: jnp.broadcast_to(a, (4,) + a.shape), result())
    flat = flat.replace(seconds_walked=jnp.asarray(walked))
    f = lambda t, m: float(fitness.fitness_from_result(result(seconds_walked=t), torque=m))  # noqa: E731
    cap, _ = fitness._reduce(flat, 1, cfg)
    applied, _ = fitness._reduce(flat, 1, dataclasses.replace(cfg, torque_measure="applied"))
    assert float(cap[0]) == pytest.approx((f(10.0, "cap") + f(8.0, "cap")) / 2, rel=1e-6)
    assert float(applied[0]) == pytest.approx((f(10.0, "applied") + f(8.0, "applied")) / 2)
    assert float(cap[0]) < float(applied[0])
    assert fitness.select_config(cfg, 4).torque_measure == "cap"


def test_push_cap_reaches_the_walks_and_a_bad_one_is_refused():
    assert fitness.EvalConfig().sim_config().push_max_n == sim.SimConfig().push_max_n == 250.0
    assert fitness.EvalConfig(push_max_n=1000.0).sim_config().push_max_n == 1000.0
    fitness.EvalConfig(push_max_n=1000.0).validate()
    for bad in (0.0, -5.0, float("inf"), float("nan"), 2e4):
        with pytest.raises(ValueError, match="push_max_n must be in"):
            fitness.EvalConfig(push_max_n=bad).validate()


def test_push_point_reaches_the_walks_and_a_bad_one_is_refused():
    assert fitness.EvalConfig().sim_config().push_point == "com"
    assert fitness.EvalConfig(push_point="hip").sim_config().push_point == "hip"
    fitness.EvalConfig(push_point="hip").validate()
    with pytest.raises(ValueError, match="push_point must be one of"):
        fitness.EvalConfig(push_point="toe").validate()


def test_pitch_reference_picks_x_and_reaches_the_score_and_the_selection():
    """--pitch-reference push: x is the mean gap to the push-cancelling lean (0.125 rad in
    `result()`) instead of the mean |pitch| (0.25), so the same walks score higher by
    (1 + 0.25) / (1 + 0.125); the champion's selection keeps the reference."""
    assert float(fitness.fitness_terms(result(), "si")[3]) == 0.25
    assert float(fitness.fitness_terms(result(), "si", "applied", "push")[3]) == 0.125
    up = float(fitness.fitness_from_result(result()))
    push = float(fitness.fitness_from_result(result(), pitch="push"))
    assert push == pytest.approx(up * 1.25 / 1.125, rel=1e-6)
    cfg = fitness.EvalConfig(trials=2, pitch_reference="push")
    flat = jax.tree.map(lambda a: jnp.broadcast_to(a, (4,) + a.shape), result())
    got, _ = fitness._reduce(flat, 1, cfg)
    assert float(got[0]) == pytest.approx(push, rel=1e-6)
    assert fitness.select_config(cfg, 4).pitch_reference == "push"
    with pytest.raises(ValueError, match="pitch_reference must be one of"):
        fitness.EvalConfig(pitch_reference="tilt").validate()
    with pytest.raises(ValueError, match="pitch_reference"):
        fitness.fitness_terms(result(), pitch="tilt")
