"""Orbax checkpoints: exact round trip, retention, refusals, bit-identical resume."""

import dataclasses
import json

import jax
import numpy as np
import pytest

from tangojax import checkpoint, ga, problems

CFG = ga.GAConfig(islands=2, pop=6)
GENES = 3
TRACES = []


def _fit(key, x):
    TRACES.append(1)  # only while tracing
    # Uses the key, so a wrong restored key would change the results.
    return problems.sphere(GENES)(key, x) + 1e-3 * jax.random.uniform(key, x.shape[:1])


@pytest.fixture(scope="module")
def step():
    return ga.make_step(CFG, _fit)


def _run(step, s, n):
    for _ in range(n):
        s, _ = step(s)
    return s


def _sig(tree):
    return [(x.shape, x.dtype, x.weak_type) for x in jax.tree.leaves(tree)]


def test_round_trip_is_exact_and_resume_is_bit_identical(step, tmp_path):
    s0 = ga.init(jax.random.PRNGKey(7), CFG, GENES)
    straight = _run(step, s0, 9)
    mid = _run(step, s0, 4)
    checkpoint.save(tmp_path, mid, CFG, meta={"seed": 7})
    restored = checkpoint.restore_latest(tmp_path, CFG, expect={"seed": 7})
    assert _sig(restored) == _sig(mid)  # same dtypes, no weak types: no recompilation
    for a, b in zip(jax.tree.leaves(restored), jax.tree.leaves(mid), strict=True):
        np.testing.assert_array_equal(a, b)
    resumed = _run(step, restored, 5)
    for a, b in zip(jax.tree.leaves(resumed), jax.tree.leaves(straight), strict=True):
        np.testing.assert_array_equal(a, b)
    assert len(TRACES) == 1
    if hasattr(step, "_cache_size"):  # the restored state reuses the same executable
        assert step._cache_size() == 1
    assert checkpoint.read_metadata(tmp_path) == {"seed": 7}


def test_keeps_only_the_last_three(step, tmp_path):
    s = ga.init(jax.random.PRNGKey(0), CFG, GENES)
    for _ in range(5):
        s, _ = step(s)
        checkpoint.save(tmp_path, s, CFG)
    checkpoint.save(tmp_path, s, CFG)  # saving the same generation again is a no-op
    assert sorted(int(p.name) for p in tmp_path.iterdir()) == [3, 4, 5]
    assert checkpoint.latest_generation(tmp_path) == 5
    assert int(checkpoint.restore_latest(tmp_path, CFG).generation) == 5


def test_restore_population_reads_any_run_under_its_own_config(step, tmp_path):
    """The population that seeds a new run (tango.py --init RUN_DIR) needs no config given."""
    s = _run(step, ga.init(jax.random.PRNGKey(3), CFG, GENES), 2)
    checkpoint.save(tmp_path, s, CFG, meta={"seed": 3})
    gen, pop = checkpoint.restore_population(tmp_path)
    assert gen == 2 and pop.shape == (2, 6, GENES)
    np.testing.assert_array_equal(pop, np.asarray(s.genomes))
    with pytest.raises(checkpoint.CheckpointError, match="no checkpoint found"):
        checkpoint.restore_population(tmp_path / "none")


def test_refuses_changed_config_naming_the_field(tmp_path):
    checkpoint.save(tmp_path, ga.init(jax.random.PRNGKey(0), CFG, GENES), CFG, meta={"seed": 1})
    with pytest.raises(checkpoint.CheckpointError, match="'pop'") as e:
        checkpoint.restore_latest(tmp_path, ga.GAConfig(islands=2, pop=7))
    assert e.value.field == "pop"
    with pytest.raises(checkpoint.CheckpointError, match="'mutation_init'"):
        checkpoint.restore_latest(tmp_path, ga.GAConfig(islands=2, pop=6, mutation_init=0.3))
    with pytest.raises(checkpoint.CheckpointError, match="'seed'") as e:
        checkpoint.restore_latest(tmp_path, CFG, expect={"seed": 2})
    assert e.value.field == "seed"
    with pytest.raises(checkpoint.CheckpointError, match="num_genes"):
        checkpoint.restore_latest(tmp_path, CFG, num_genes=GENES + 1)


def test_settings_added_later_resume_old_checkpoints_at_their_old_value(tmp_path):
    """A key of `expect` that an older checkpoint lacks matches only its `defaults` value."""
    checkpoint.save(tmp_path, ga.init(jax.random.PRNGKey(0), CFG, GENES), CFG, meta={"seed": 1})
    old = {"eval.early_exit": True}
    info = checkpoint.check_compatible(tmp_path, CFG, expect={"seed": 1, **old}, defaults=old)
    assert info["step"] == 0
    with pytest.raises(checkpoint.CheckpointError, match="'eval.early_exit'") as e:
        checkpoint.restore_latest(tmp_path, CFG, expect={"seed": 1, "eval.early_exit": False},
                                  defaults=old)  # fmt: skip
    assert e.value.field == "eval.early_exit"
    with pytest.raises(checkpoint.CheckpointError, match="'eval.early_exit'"):  # no defaults
        checkpoint.check_compatible(tmp_path, CFG, expect={"seed": 1, **old})


@pytest.mark.parametrize(
    "field, other, said",
    [("mutation_gene_prob", 0.2, "1.0.*0.2"), ("gene_floor", ((0, 0.5),), r"\[\].*\[\[0, 0.5\]\]")],
)
def test_ga_fields_added_later_read_as_their_default_in_old_checkpoints(
    tmp_path, monkeypatch, field, other, said
):
    """A checkpoint written before a GAConfig field existed (mutation_gene_prob: every gene
    mutated; gene_floor: no floor) resumes with its default, which is what such a run did, and
    refuses any other value."""
    new = checkpoint.config_dict

    def before_the_field(cfg):
        return {k: v for k, v in new(cfg).items() if k != field}

    monkeypatch.setattr(checkpoint, "config_dict", before_the_field)
    checkpoint.save(tmp_path, ga.init(jax.random.PRNGKey(0), CFG, GENES), CFG, meta={"seed": 1})
    monkeypatch.setattr(checkpoint, "config_dict", new)
    assert checkpoint.check_compatible(tmp_path, CFG, expect={"seed": 1})["step"] == 0
    changed = dataclasses.replace(CFG, **{field: other})
    with pytest.raises(checkpoint.CheckpointError, match=f"'{field}'.*{said}"):
        checkpoint.check_compatible(tmp_path, changed)


def test_a_gene_floor_resumes_from_its_json_and_refuses_another(tmp_path):
    floored = dataclasses.replace(CFG, gene_floor=((1, 0.25),))
    checkpoint.save(tmp_path, ga.init(jax.random.PRNGKey(0), floored, GENES), floored, meta={})
    # what config.json gives back: lists, not tuples
    again = ga.GAConfig(**json.loads(json.dumps(dataclasses.asdict(floored))))
    assert again == floored and hash(again) == hash(floored)
    assert checkpoint.check_compatible(tmp_path, again)["step"] == 0
    for other in ((), ((1, 0.5),), ((0, 0.25),)):
        with pytest.raises(checkpoint.CheckpointError, match="'gene_floor'"):
            checkpoint.check_compatible(tmp_path, dataclasses.replace(CFG, gene_floor=other))


def test_refuses_when_there_is_no_checkpoint_and_creates_nothing(tmp_path):
    missing = tmp_path / "nope"
    with pytest.raises(checkpoint.CheckpointError, match="no checkpoint"):
        checkpoint.restore_latest(missing, CFG)
    assert not missing.exists()
    (tmp_path / "empty").mkdir()
    with pytest.raises(checkpoint.CheckpointError, match="no checkpoint"):
        checkpoint.restore_latest(tmp_path / "empty", CFG)


def test_evosax_state_round_trips(tmp_path):
    cfg = ga.GAConfig(islands=2, pop=6, strategy="CMA_ES")
    s = ga.init(jax.random.PRNGKey(1), cfg, GENES)
    s = s.replace(generation=s.generation + 3)
    checkpoint.save(tmp_path, s, cfg)
    r = checkpoint.restore_latest(tmp_path, cfg)
    assert jax.tree.structure(r) == jax.tree.structure(s) and _sig(r) == _sig(s)
    for a, b in zip(jax.tree.leaves(r), jax.tree.leaves(s), strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(checkpoint.CheckpointError, match="'strategy'"):
        checkpoint.restore_latest(tmp_path, ga.GAConfig(islands=2, pop=6, strategy="SimpleGA"))
