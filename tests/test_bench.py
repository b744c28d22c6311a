"""experiments/bench.py: a tiny CPU run writes every JSON field and the Markdown; bad input."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "experiments" / "bench.py"
TINY = ["--sizes", "4", "--steps", "20", "--episode-seconds", "0.1", "--cpu-rollouts", "4",
        "--cpu-steps", "20", "--generations", "1", "--trials", "1", "--islands", "2", "--pop", "2",
        "--repeats", "1", "--cpu-threads", "2", "--fast-compile",
        "--cpu-devices", "2"]  # fmt: skip
ROW_KEYS = {"rollouts", "steps", "trace_s", "compile_s", "run_s", "run_s_mean", "run_s_min",
            "steps_per_s", "peak_bytes_in_use", "compiled_bytes"}  # fmt: skip
# One worker builds the module's `report` (a ~60 s bench run); split over two, each built its own.
pytestmark = pytest.mark.xdist_group("bench")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    proc = subprocess.run([sys.executable, str(SCRIPT), "--out", str(out), *TINY], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(out.read_text()), out.with_suffix(".md").read_text()


def test_environment(report):
    e = report[0]["environment"]
    for key in ("device_kind", "platform", "jax", "jaxlib", "mujoco", "mujoco_mjx", "python",
                "xla_flags", "cpu_cores", "timestep_s", "fast_compile"):  # fmt: skip
        assert key in e, key
    assert e["platform"] == "cpu" and e["fast_compile"] is True
    assert e["solver"]["iterations"] >= 1 and e["solver"]["ls_iterations"] >= 1


def test_physics_and_evaluation(report):
    rep = report[0]
    for sec in ("physics", "evaluation"):
        (row,) = rep[sec]["rows"]
        assert ROW_KEYS <= row.keys(), sec
        assert row["rollouts"] == 4 and row["steps"] == 20 and row["steps_per_s"] > 0
        assert row["peak_bytes_in_use"] is None  # CPU reports no device memory
        assert row["compiled_bytes"] is None or row["compiled_bytes"]["total"] >= 0
    assert rep["evaluation"]["rows"][0]["ratio_to_physics"] > 0


def test_generation(report):
    g = report[0]["generation"]
    assert g["rollouts"] == 2 * 2 * 1 * 2 and g["episode_steps"] == 20
    assert len(g["generation_s"]) == 1 and g["generation_s_mean"] > 0 and g["compile_s"] > 0
    assert g["projected_run_s"] == pytest.approx(800 * g["generation_s_mean"])
    assert g["steps_per_s"] > 0 and "projected_run_h" in g
    # --cpu-devices 2: the generation's walks split over 2 CPU devices
    assert g["devices"] == 2 and report[0]["environment"]["device_count"] == 2


def test_native(report):
    n = report[0]["native"]
    rows = [(r["method"], r["early_exit"]) for r in n["rows"]]
    assert rows == [(m, e) for e in (False, True) for m in ("rollout", "threads", "processes")]
    assert n["extrapolated"] and n["extrapolation_factor"] == pytest.approx(2.0)
    assert n["controller_max_abs_diff"]["max"] < 1e-3  # numpy port == controller.step
    for r in n["rows"]:
        assert r["wall_s"] > 0 and r["projected_generation_s"] == pytest.approx(2 * r["wall_s"])
        assert 0 < r["simulated_steps"] <= r["rollouts"] * r["steps"]
    by = {(r["method"], r["early_exit"]): r for r in n["rows"]}
    # threads and processes run the same chunks with the same seeds: identical walks, and
    # stopping a fallen walk changes nothing it accrues
    fit = {by[m, e]["mean_fitness"] for m in ("threads", "processes") for e in (False, True)}
    assert len(fit) == 1
    assert not n["best_early_exit"] and n["early_exit_projected_generation_s"] > 0
    c = report[0]["comparison"]
    assert c["speedup"] == pytest.approx(c["native_generation_s"] / c["jax_generation_s"])
    assert c["speedup_vs_early_exit"] > 0


def test_markdown(report):
    md = report[1]
    for title in ("Physics only", "Full evaluation", "One GA generation", "Native MuJoCo",
                  "JAX vs native", "--fast-compile"):  # fmt: skip
        assert title in md, title
    assert "(0.1 s) on 2 device(s)." in md
    assert report[0]["find_max"] is None and report[0]["total_s"] > 0


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--sizes", "0"], "--sizes"),
        (["--steps", "x"], "--steps"),
        (["--cpu-rollouts", "9999"], "--cpu-rollouts"),
        (["--cpu-steps", "21"], "--cpu-steps"),
        (["--cpu-methods", "rollout,gpu"], "--cpu-methods"),
        (["--sections", "physics,nope"], "--sections"),
        (["--cpu-early-exit", "maybe"], "--cpu-early-exit"),
        (["--episode-seconds", "0.001"], "--episode-seconds"),
        (["--out", "bench.txt"], "--out"),
        (["--find-max", "--max-rollouts", "4"], "--max-rollouts"),
        (["--cpu-devices", "0"], "--cpu-devices"),
    ],
)
def test_bad_input(args, flag, capsys):
    bench = _bench()
    with pytest.raises(SystemExit) as e:
        bench.parse(["--out", "x/bench.json", *TINY, *args])  # the last occurrence wins
    assert e.value.code != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and flag in err, err


def test_cpu_devices_after_jax_started_is_one_line(tmp_path, capsys):
    import jax

    assert len(jax.devices("cpu")) == 1  # this process has run JAX: too late to ask for 2
    out = tmp_path / "bench.json"
    with pytest.raises(SystemExit) as e:
        _bench().main(["--out", str(out), *TINY])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and len(err.splitlines()) == 1 and "--cpu-devices" in err, err
    assert not out.exists()


FLAGS = ("--out --sections --sizes --steps --repeats --warmup --iterations --ls-iterations "
         "--unroll --seed --islands --pop --trials --episode-seconds --generations "
         "--project-generations --cpu-rollouts --cpu-steps --cpu-threads --cpu-methods "
         "--cpu-early-exit --find-max --max-rollouts --find-max-steps "
         "--fast-compile --cpu-devices").split()  # fmt: skip


def test_help_lists_every_flag(capsys):
    with pytest.raises(SystemExit) as e:
        _bench().parse(["--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    assert all(f in text for f in FLAGS), [f for f in FLAGS if f not in text]


def _bench():
    if str(SCRIPT.parent) not in sys.path:
        sys.path.insert(0, str(SCRIPT.parent))
    import bench

    return bench
