"""Body: `apply` against MuJoCo's own compiler, physics sanity, timestep accuracy."""

import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mujoco import mjx

from tangojax import body

# Every float field that depends on the body; apply must reproduce the compiler on all of them.
BODY_FIELDS = (
    "body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos", "body_quat",
    "body_subtreemass", "body_invweight0", "dof_invweight0", "dof_M0", "actuator_acc0",
    "geom_pos", "geom_quat", "geom_size", "geom_rbound", "geom_aabb", "jnt_pos", "qpos0",
)  # fmt: skip
# Discrete fields the compiler derives from values; they must not change with the body.
DISCRETE_FIELDS = ("body_sameframe", "geom_sameframe", "body_simple", "dof_simplenum")


def compiled(params):
    return mujoco.MjModel.from_xml_string(body.to_mjcf(params))


@pytest.fixture(scope="module")
def apply_jit():
    return jax.jit(body.apply)


@pytest.fixture(scope="module")
def random_bodies():
    keys = jax.random.split(jax.random.PRNGKey(7), 5)
    corners = [
        body.from_genes(jnp.zeros(body.NUM_GENES)),
        body.from_genes(jnp.ones(body.NUM_GENES)),
    ]
    return [body.nominal()] + corners + [body.sample(k) for k in keys]


def test_nominal_body_matches_paper():
    p = body.nominal()
    assert float(p.total_mass_kg()) == pytest.approx(42.0, abs=1e-3)
    assert float(p.waist_mass_kg + p.torso_mass_kg) == pytest.approx(32.0, abs=1e-3)
    assert float(p.waist_radius_m) == pytest.approx(float(p.leg_length_m) / 3)
    assert float(p.torso_length_m) == pytest.approx(
        2 * float(p.leg_length_m) + float(p.leg_length_m) / 6
    )
    m = body.base_mj_model()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    top = d.geom_xpos[2, 2] + m.geom_size[2, 1] + m.geom_size[2, 0]
    assert 0.9 < top < 1.2, f"nominal height {top:.3f} m is not about 1 m"
    assert m.nq == body.NQ and m.nu == 6 and m.nv == 9


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=body.NUM_GENES, max_size=body.NUM_GENES))
def test_mass_ordering_by_construction(genes):
    p = body.from_genes(jnp.asarray(genes))
    assert float(p.foot_mass_kg) < float(p.shank_mass_kg) < float(p.thigh_mass_kg)
    for name, lo, hi, _, _ in body.GENE_TABLE:
        if hasattr(p, name):
            assert lo - 1e-6 <= float(getattr(p, name)) <= hi + 1e-6


def test_apply_matches_compiler(base_model, apply_jit, random_bodies):
    for p in random_bodies:
        ref_mj = compiled(p)
        ref = mjx.put_model(ref_mj)
        got = apply_jit(base_model, p)
        for f in BODY_FIELDS:
            a, b = np.asarray(getattr(got, f)), np.asarray(getattr(ref, f))
            np.testing.assert_allclose(a, b, rtol=2e-5, atol=1e-6, err_msg=f)
        for f in DISCRETE_FIELDS:
            np.testing.assert_array_equal(getattr(base_model, f), getattr(ref_mj, f), err_msg=f)
        np.testing.assert_allclose(got.stat.meaninertia, ref_mj.stat.meaninertia, rtol=2e-5)
        np.testing.assert_allclose(got.stat.meanmass, ref_mj.stat.meanmass, rtol=2e-5)


def test_apply_covers_every_field_that_changes(base_model, apply_jit, random_bodies):
    """Any MJX model array that differs between two compiled bodies must be one apply sets."""
    a, b = compiled(random_bodies[1]), compiled(random_bodies[2])
    changed = set()
    mjx_fields = {f.name for f in base_model.fields()}
    for name in sorted(mjx_fields & set(dir(a))):
        va, vb = getattr(a, name, None), getattr(b, name, None)
        if isinstance(va, np.ndarray) and va.shape == np.shape(vb) and not np.array_equal(va, vb):
            changed.add(name)
    # stat.* extent/center and dof_length only feed visualisation and the Python viewer
    allowed = set(BODY_FIELDS) | {"dof_length"}
    assert changed <= allowed, f"apply does not set {sorted(changed - allowed)}"


def test_mass_matrix_matches_at_random_poses(base_model, apply_jit, random_bodies):
    rng = np.random.default_rng(0)

    @jax.jit
    def mass_matrix(m, qpos):
        d = mjx.make_data(m).replace(qpos=qpos)
        d = mjx.kinematics(m, d)
        d = mjx.com_pos(m, d)
        d = mjx.crb(m, d)
        return mjx._src.support.full_m(m, d)

    for p in random_bodies[:4]:
        ref = compiled(p)
        got_m = apply_jit(base_model, p)
        for _ in range(3):
            q = np.concatenate([rng.normal(0, 0.2, 2), rng.uniform(-0.5, 0.5, 7)])
            q[4] = q[7] = abs(q[4])
            d = mujoco.MjData(ref)
            d.qpos[:] = q
            mujoco.mj_forward(ref, d)
            dense = np.zeros((ref.nv, ref.nv))
            mujoco.mj_fullM(ref, d, dense)
            np.testing.assert_allclose(mass_matrix(got_m, jnp.asarray(q, jnp.float32)), dense,
                                       rtol=1e-4, atol=1e-5)  # fmt: skip


def test_trajectory_matches_compiled_model(base_model, apply_jit, random_bodies, roll_fn):
    p = random_bodies[3]
    ref = mjx.put_model(compiled(p))
    got = apply_jit(base_model, p)
    t = np.arange(100) * body.TIMESTEP_S
    ctrl = jnp.asarray(np.stack([np.sin(3 * t + k) * 8.0 for k in range(6)], 1), jnp.float32)
    _, (qa, _, fa) = roll_fn(got, mjx.make_data(got), ctrl)
    _, (qb, _, fb) = roll_fn(ref, mjx.make_data(ref), ctrl)
    np.testing.assert_allclose(qa, qb, atol=1e-4)
    np.testing.assert_allclose(fa, fb, atol=1e-2 * float(p.total_mass_kg()) * 9.81)
    # and against native MuJoCo (float64 CPU), looser: float32 vs float64 over 1 s
    m = compiled(p)
    d = mujoco.MjData(m)
    native = []
    for u in np.asarray(ctrl):
        d.ctrl[:] = u
        mujoco.mj_step(m, d)
        native.append(d.qpos.copy())
    err = np.abs(np.asarray(qa) - np.array(native)).max(axis=1)
    print("max |MJX - native MuJoCo| qpos error at 0.1/0.25/0.5 s:", err[[19, 49, 99]])
    assert err[49] < 1e-2 and err[99] < 5e-2


def test_vmap_over_64_bodies(base_model, roll_fn):
    keys = jax.random.split(jax.random.PRNGKey(3), 64)
    params = jax.vmap(body.sample)(keys)
    models = jax.vmap(body.apply, in_axes=(None, 0))(base_model, params)
    assert models.body_mass.shape == (64, 8)
    axes = jax.tree.map(lambda x: 0 if getattr(x, "ndim", 0) and x.shape[:1] == (64,) else None,
                        models)  # fmt: skip
    batched = jax.jit(jax.vmap(lambda m: roll_fn(m, mjx.make_data(m), jnp.zeros((30, 6)))[1][0],
                               in_axes=(axes,)))  # fmt: skip
    q = np.asarray(batched(models))
    assert q.shape == (64, 30, 9) and np.all(np.isfinite(q))
    finals = q[:, -1]
    assert len({tuple(np.round(r, 6)) for r in finals}) == 64, "bodies should differ"
    # a second batch of different bodies reuses the compiled function
    n_cache = batched._cache_size()
    params2 = jax.vmap(body.sample)(jax.random.split(jax.random.PRNGKey(4), 64))
    batched(jax.vmap(body.apply, in_axes=(None, 0))(base_model, params2))
    assert batched._cache_size() == n_cache


def test_timestep_accuracy():
    """Passive standing then falling: 5 ms stays within tolerance of a 4× finer timestep
    (pitch 0.03 rad, hip height 1 cm over 1.2 s). experiments/accuracy.py is the same check for
    cheaper solver settings."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
    import accuracy

    (row,) = accuracy.accuracy_rows([(body.SOLVER_ITERATIONS, body.LS_ITERATIONS)], 1.2)
    assert row["max_pitch_rad"] > 0.3, "the body should have started to fall"
    assert row["max_pitch_err_rad"] < 0.03 and row["max_hip_err_m"] < 0.01, row
    assert row["passes"]
