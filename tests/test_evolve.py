"""Compiled multi-generation chunks and the run driver (files, checkpoints, resume)."""

import json

import jax
import numpy as np
import pytest

from tangojax import checkpoint, evolve, ga, problems

CFG = ga.GAConfig(islands=2, pop=8, migration_interval=2)
GENES = 5
FIT = problems.sphere(GENES)
K = 4


@pytest.fixture(scope="module")
def step():
    return ga.make_step(CFG, FIT)


@pytest.fixture(scope="module")
def run_chunk():
    return evolve.make_run_chunk(CFG, FIT, K)


def _leaves_equal(a, b):
    la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
    # equal_nan: Metrics.selected is nan without champion selection
    same = (np.array_equal(x, y, equal_nan=True) for x, y in zip(la, lb, strict=True))
    return len(la) == len(lb) and all(same)


def test_scan_of_k_generations_equals_k_single_steps(step, run_chunk):
    s0 = ga.init(jax.random.PRNGKey(3), CFG, GENES)
    s_steps, rows = s0, []
    for _ in range(K + 2):
        s_steps, m = step(s_steps)
        rows.append(m)
    s_chunk, ms = run_chunk(s0)  # K generations in one call
    s_chunk, ms2 = run_chunk(s_chunk, 2)  # a short chunk: same compiled function
    assert int(s_chunk.generation) == K + 2
    assert _leaves_equal(s_chunk, s_steps)  # bit-identical on CPU
    stacked = [jax.tree.map(lambda x, i=i: x[i], ms) for i in range(K)]
    stacked += [jax.tree.map(lambda x, i=i: x[i], ms2) for i in range(2)]
    assert all(_leaves_equal(a, b) for a, b in zip(stacked, rows, strict=True))
    # Skipped iterations of the short chunk are placeholders, not generations.
    assert np.asarray(ms2.generation).tolist() == [K, K + 1, -1, -1]
    assert evolve.metrics_rows(ms2, 2)[1]["generation"] == K + 1
    if hasattr(run_chunk.jitted, "_cache_size"):
        assert run_chunk.jitted._cache_size() == 1


def _metrics(path):
    return [{k: v for k, v in json.loads(ln).items() if k != "wall_s"} for ln in open(path)]


@pytest.fixture(scope="module")
def straight_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("straight")
    res = evolve.run(CFG, FIT, GENES, out_dir=out, generations=14, seed=5, chunk=K,
                     checkpoint_every=4, run_meta={"seed": 5}, progress=False,
                     log=lambda s: None)  # fmt: skip
    return out, res


def test_run_writes_metrics_checkpoints_and_champion(straight_run):
    out, res = straight_run
    rows = [json.loads(ln) for ln in open(out / evolve.METRICS_FILE)]
    assert [r["generation"] for r in rows] == list(range(14))
    for key in ("best_fitness", "mean_fitness", "mutation", "wall_s", "best_so_far"):
        assert all(isinstance(r[key], float) for r in rows), key
    assert all(b["wall_s"] >= a["wall_s"] for a, b in zip(rows, rows[1:], strict=False))
    assert rows[-1]["best_so_far"] == float(res.state.best_fitness)
    assert not res.stopped and int(res.state.generation) == 14
    # Checkpoints at 4, 8, 12 and the end (14); only the newest 3 are kept.
    ckpts = sorted(int(p.name) for p in (out / evolve.CHECKPOINT_DIR).iterdir() if p.is_dir())
    assert ckpts == [8, 12, 14]
    champ = np.load(out / evolve.CHAMPION_FILE)
    np.testing.assert_array_equal(champ["genes"], res.state.best_genome)
    assert float(champ["fitness"]) == float(res.state.best_fitness)
    assert int(champ["generation"]) == int(res.state.best_generation)
    assert int(champ["seed"]) == 5 and str(champ["strategy"]) == "paper"


def test_resume_gives_exactly_the_uninterrupted_run(straight_run, tmp_path):
    out_a, res_a = straight_run
    kw = dict(seed=5, chunk=K, checkpoint_every=4, run_meta={"seed": 5}, progress=False,
              log=lambda s: None)  # fmt: skip
    evolve.run(CFG, FIT, GENES, out_dir=tmp_path, generations=6, **kw)  # "interrupted" at 6
    res_b = evolve.run(CFG, FIT, GENES, out_dir=tmp_path, generations=14, resume=True, **kw)
    assert _leaves_equal(res_a.state, res_b.state)
    assert _metrics(out_a / evolve.METRICS_FILE) == _metrics(tmp_path / evolve.METRICS_FILE)
    a, b = np.load(out_a / evolve.CHAMPION_FILE), np.load(tmp_path / evolve.CHAMPION_FILE)
    np.testing.assert_array_equal(a["genes"], b["genes"])


def test_a_run_with_champion_selection_resumes_exactly_with_its_waiting_candidates(tmp_path):
    cfg = ga.GAConfig(islands=2, pop=8, migration_interval=2, select_top=3)
    select_fn = problems.sphere_select(GENES)
    kw = dict(seed=5, chunk=K, checkpoint_every=4, run_meta={"seed": 5}, progress=False,
              log=lambda s: None, select_fn=select_fn)  # fmt: skip
    a, b = tmp_path / "a", tmp_path / "b"
    res_a = evolve.run(cfg, FIT, GENES, out_dir=a, generations=10, **kw)
    evolve.run(cfg, FIT, GENES, out_dir=b, generations=5, **kw)  # stopped with 3 waiting
    res_b = evolve.run(cfg, FIT, GENES, out_dir=b, generations=10, resume=True, **kw)
    assert int(res_b.state.candidates.generation) == 9
    assert _leaves_equal(res_a.state, res_b.state)
    assert _metrics(a / evolve.METRICS_FILE) == _metrics(b / evolve.METRICS_FILE)
    champ = np.load(b / evolve.CHAMPION_FILE)  # the champion's score is the sphere's own
    assert float(champ["fitness"]) == pytest.approx(float(FIT(None, champ["genes"][None])[0]))


def test_fresh_run_refuses_a_folder_with_checkpoints(straight_run):
    out, _ = straight_run
    with pytest.raises(ValueError, match="already holds checkpoints"):
        evolve.run(CFG, FIT, GENES, out_dir=out, generations=2, progress=False)
    # A changed config is refused on resume, naming the field.
    other = ga.GAConfig(islands=2, pop=8, migration_interval=3)
    with pytest.raises(checkpoint.CheckpointError, match="migration_interval"):
        evolve.run(other, FIT, GENES, out_dir=out, generations=20, resume=True, progress=False)
