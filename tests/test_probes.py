"""results/probes: summarise_tests.py's rows and carry rates of EVOLUTION.md's test tables
(sessions 44-46), save_members.py (session 45) and run_tests.sh (session 47)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

PROBES = Path(__file__).resolve().parents[1] / "results" / "probes"
sys.path.insert(0, str(PROBES))

import summarise_tests  # noqa: E402


def _load_json(rows, course_m=60.0):
    """A load.py result: rows of (load %, torque per metre N·s, [(fell, distance m), ...])."""
    return {
        "distance_m": course_m,
        "loads": [
            {"load_pct": pct, "torque_over_distance_nms": t,
             "walks": [{"fell": f, "distance_m": d} for f, d in walks]}
            for pct, t, walks in rows
        ],
    }  # fmt: skip


def test_a_carry_is_no_fall_and_at_least_98_pct_of_the_course():
    up = [(False, 61.0), (False, 74.0)]  # went on past the course: still carried
    assert summarise_tests.carried(_load_json([(0, 1, up)])["loads"][0], 60.0)
    short = {"walks": [{"fell": False, "distance_m": 58.7}]}  # 97.8 %: not carried
    assert not summarise_tests.carried(short, 60.0)
    fell_late = {"walks": [{"fell": True, "distance_m": 60.0}]}
    assert not summarise_tests.carried(fell_late, 60.0)


def test_load_cells_give_the_unbroken_run_from_0_pct_its_ratio_and_the_rest():
    ok, bad = [(False, 60.0)], [(True, 3.0)]
    d = _load_json([(0, 100.0, ok), (50, 120.0, ok), (100, 150.0, bad), (150, 160.0, ok)])
    assert summarise_tests.load_cells(d) == "up to 50 % (1.20x); also 150 %"
    d = _load_json([(0, 100.0, bad), (50, 120.0, ok)])
    assert summarise_tests.load_cells(d) == "none from 0 %; also 50 %"
    d = _load_json([(0, 100.0, ok), (200, 151.0, ok)])  # the paper's Fig. 6 figure
    assert summarise_tests.load_cells(d) == "up to 200 % (1.51x)"


def test_velocity_cells_count_the_walks_that_stayed_up():
    d = {"sweep": [{"desired_m_s": 0.1, "mean_abs_actual_m_s": 0.2134,
                    "walks": [{"fell": False}, {"fell": True}, {"fell": False}]}]}  # fmt: skip
    assert summarise_tests.velocity_cells(d) == ["+0.1: 2/3 (0.213)"]


@pytest.mark.parametrize(
    "name, load, steps",
    [  # session 44's table (results/EVOLUTION.md), from the committed JSONs
        ("blend_a73_a74_a0.5", "up to 116 % (1.34x)", "100.0 / 90.1 / 22.9"),
        ("g22_gen289", "up to 84 % (1.18x); also 105, 116 %", "100.0 / 91.6 / 24.1"),
    ],
)
def test_the_committed_rows(name, load, steps):
    out = subprocess.run([sys.executable, str(PROBES / "summarise_tests.py"), name],
                         capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert f"load.py 60 m: {load}\n" in out + "\n", out
    assert f"noise steps 0 / 10 / 50 %: {steps}" in out, out


def test_a_missing_test_says_not_run_and_an_unknown_name_is_one_line_exit_1(tmp_path, monkeypatch):
    monkeypatch.setattr(summarise_tests, "HERE", tmp_path)
    load = _load_json([(0.0, 100.0, [(False, 60.0)]), (100.0, 120.0, [(True, 12.0)])])
    (tmp_path / "x_load.json").write_text(json.dumps(load))
    out = summarise_tests.summary("x")
    assert "velocity: not run (no x_velocity_7x10x20s.json)" in out, out
    assert "noise steps 0 / 10 / 50 %: not run (no x_noise_internal_0_10_50.json)" in out, out
    assert out.endswith("load.py 60 m: up to 0 % (1.00x)"), out
    with pytest.raises(SystemExit, match="NAME: no y_<test>.json"):
        summarise_tests.summary("y")


def test_rates_count_each_walk_at_each_load():
    d = _load_json([(0.0, 100.0, [(False, 60.0), (True, 59.9)]),
                    (100.0, 130.0, [(False, 58.7), (False, 58.9)]),  # 58.7 < 98 % of 60 m
                    (200.0, 150.0, [(False, 61.0), (False, 75.0)])])  # fmt: skip
    assert summarise_tests.rate_cells(d) == "0:1/2 100:1/2 200:2/2\n  carried 4 of 6 walks"


def test_the_committed_rates():
    # session 46's table: climb58 over load.py's course with --trials 3 --seed 1
    out = subprocess.run([sys.executable, str(PROBES / "summarise_tests.py"), "--rates",
                          "climb58_load_seed1_3trials"],
                         capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert "126:3/3 137:0/3 147:1/3 158:1/3 168:2/3 179:3/3 189:1/3 200:0/3" in out, out
    assert "carried 46 of 60 walks" in out, out
    p = subprocess.run([sys.executable, str(PROBES / "summarise_tests.py"), "--rates"],
                       capture_output=True, text=True)  # fmt: skip
    assert p.returncode == 1 and p.stderr.startswith("usage:"), p.stderr


def test_no_name_is_a_usage_line_and_exit_1():
    p = subprocess.run([sys.executable, str(PROBES / "summarise_tests.py")],
                       capture_output=True, text=True)  # fmt: skip
    usage = "usage: summarise_tests.py [--rates] NAME"
    assert p.returncode == 1 and p.stderr.startswith(usage), p.stderr


def test_save_members_writes_the_population_members_with_their_run_and_refuses_a_bad_index(
    tmp_path,
):
    import numpy as np
    from _run import latest_population
    from save_members import save_members

    from tangojax import genome

    run = PROBES.parents[0] / "gpu_run" / "g24"  # its committed checkpoint 160 (session 45)
    gen, pop, _, meta = latest_population(run)
    (out,) = save_members(run, "m", [58], tmp_path)
    genes, saved = genome.load(str(out))
    np.testing.assert_array_equal(genes, pop[58])
    assert saved["screened_from"] == f"{run} generation {gen} #58"
    assert saved["eval_max_load_pct"] == meta["eval_max_load_pct"] == 150.0  # the run's settings
    with pytest.raises(SystemExit, match=r"INDEX must be in \[0, 100\)"):
        save_members(run, "m", [100], tmp_path)
    assert list(tmp_path.iterdir()) == [out]  # nothing written for the bad index


# A stand-in for python: writes the JSON the named experiment writes, holding its own argv. Run
# by this interpreter (its shebang is set below), not whichever python3 PATH would find.
FAKE_PYTHON = """import json, pathlib, sys
args = sys.argv[2:]
out = pathlib.Path(args[args.index("--out") + 1])
script = pathlib.Path(sys.argv[1]).stem
if "--genome" in args and "broken" in args[args.index("--genome") + 1] and script == "noise":
    sys.exit("noise.py: a failure")
(out / f"{script}.json").write_text(json.dumps({"script": script, "argv": args}))
"""


def _run_tests(tmp_path, *args):
    fake = tmp_path / "python"
    fake.write_text(f"#!{sys.executable}\n{FAKE_PYTHON}")
    fake.chmod(0o755)
    probes, runs = tmp_path / "probes", tmp_path / "runs"
    probes.mkdir(exist_ok=True)
    env = {"PATH": os.defpath, "PYTHON": str(fake), "PROBES_DIR": str(probes),
           "RUNS_DIR": str(runs)}  # fmt: skip
    p = subprocess.run(["bash", str(PROBES / "run_tests.sh"), *args], env=env,
                       capture_output=True, text=True, timeout=60)  # fmt: skip
    return p, probes


def test_run_tests_writes_each_json_under_the_name_summarise_tests_reads(tmp_path):
    import json

    (tmp_path / "probes").mkdir()
    (tmp_path / "probes" / "g.npz").write_bytes(b"genes")
    p, probes = _run_tests(tmp_path, "g")
    assert p.returncode == 0, p.stderr
    written = {f.name: json.loads(f.read_text()) for f in probes.glob("g_*.json")}
    assert set(written) == {f"g_{s}.json" for s in summarise_tests.SUFFIX.values()}
    load, vel = written["g_load.json"], written["g_velocity_7x10x20s.json"]
    noise, load3 = written["g_noise_internal_0_10_50.json"], written["g_load_seed1_3trials.json"]
    assert load["script"] == load3["script"] == "load" and "--trials" not in load["argv"]
    assert load3["argv"][2:6] == ["--trials", "3", "--seed", "1"]
    assert vel["argv"][2:6] == ["--trials", "10", "--seconds", "20"]
    assert "--velocities=-0.3,-0.2,-0.1,0,0.1,0.2,0.3" in vel["argv"]  # 7 targets x 10 x 20 s
    assert noise["argv"][2:6] == ["--levels", "0,10,50", "--kinds", "internal"]
    assert all(d["argv"][:2] == ["--genome", str(probes / "g.npz")] for d in written.values())


def test_run_tests_reports_a_failing_test_runs_the_rest_and_refuses_bad_input(tmp_path):
    (tmp_path / "probes").mkdir()
    (tmp_path / "probes" / "broken.npz").write_bytes(b"genes")
    p, probes = _run_tests(tmp_path, "broken", "noise", "load")
    assert p.returncode == 1 and "broken noise: FAILED" in p.stderr, p.stderr
    assert "noise.py: a failure" in p.stderr  # the log's tail
    assert sorted(f.name for f in probes.glob("*.json")) == ["broken_load.json"]
    for args, said in [((), "usage:"), (("missing",), "NAME: no "), (("g.npz",), "file stem"),
                       (("broken", "walk"), "TEST must be")]:  # fmt: skip
        p, _ = _run_tests(tmp_path, *args)
        assert p.returncode == 2 and said in p.stderr, (args, p.stderr)
    assert sorted(f.name for f in probes.glob("*.json")) == ["broken_load.json"]  # nothing new


def test_trial_spread_bands_each_trial_by_its_kind_and_load():
    """trial_spread.py (session 48): per band, who stays up, the members' score spread and how
    that band's scores follow the selection score."""
    import numpy as np
    from trial_spread import band_rows

    # 3 members x 4 trials: 0 fast, 1 at 20 %, 2 at 120 %, 3 heavy
    per_trial = np.array([[1.0, 2.0, 0.5, 0.1], [3.0, 4.0, 0.5, 0.3], [5.0, 6.0, 0.5, 0.2]])
    seconds = np.full((3, 4, 2), 40.0)
    seconds[:, 2] = [[2.0, 1.0], [3.0, 1.0], [4.0, 1.0]]  # all fall at 120 %, backward first
    seconds[:, 3, 1] = 2.0  # the heavy trial's backward walks fall, its forward ones do not
    bad = seconds < 40.0
    fast, heavy = np.array([1, 0, 0, 0], bool), np.array([0, 0, 0, 1], bool)
    score = np.array([1.0, 2.0, 3.0])
    rows = band_rows(per_trial, seconds, bad, np.array([0.0, 20.0, 120.0, 200.0]), fast, heavy,
                     score, [0, 50, 100, 150, 200.01])  # fmt: skip
    by = {r["band"]: r for r in rows}
    assert list(by) == ["fast", "heavy", "0-50 %", "100-150 %"]  # 50-100 % has no trial
    assert by["fast"]["up_full_share"] == 1.0 and by["100-150 %"]["up_full_share"] == 0.0
    assert by["100-150 %"]["up_full_forward_share"] == 0.0
    assert by["heavy"]["up_full_share"] == 0.0 and by["heavy"]["up_full_forward_share"] == 1.0
    assert by["100-150 %"]["mean_seconds_up"] == 1.0  # the worse walk
    assert by["100-150 %"]["mean_seconds_up_forward"] == 3.0
    assert by["0-50 %"]["score_sd"] == pytest.approx(np.std([2.0, 4.0, 6.0]))
    assert by["0-50 %"]["corr_with_selection_score"] == pytest.approx(1.0)
    assert np.isnan(by["100-150 %"]["corr_with_selection_score"])  # no spread: no correlation
    assert by["heavy"]["corr_with_selection_score"] == pytest.approx(0.5)
    assert by["heavy"]["member_trials"] == 3 and by["0-50 %"]["trials"] == 1


@pytest.mark.parametrize(
    "args, says",
    [
        (["--every", "0"], "--every"),
        (["--max-load-pct", "0"], "--max-load-pct"),
        (["--heavy-load-pct", "2000"], "--heavy-load-pct"),
        (["--bands", "50", "10"], "--bands"),
        (["--heavy-load-pct", "185"], "--heavy-load-pct"),  # G25 has no heavy trials
    ],
)
def test_trial_spread_refuses_bad_input_in_one_line(args, says, capsys):
    from trial_spread import main

    run = PROBES.parents[0] / "gpu_run" / "g25"
    with pytest.raises(SystemExit) as e:
        main([str(run), *args])
    said = capsys.readouterr().err + ("" if isinstance(e.value.code, int) else e.value.code)
    assert e.value.code != 0 and len(said.strip().splitlines()) == 1 and says in said, said
