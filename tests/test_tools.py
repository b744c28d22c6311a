"""The single-genome tools and helpers of experiments/: walk.py, walk_trace.py, variants.py,
climb.py, plot_evolution.py, accuracy.py. In-process, tiny walks; each walk compiles one rollout
(≈ 15 s on a CPU)."""

import json
import sys
from pathlib import Path

import pytest

EXP = Path(__file__).resolve().parents[1] / "experiments"
sys.path.insert(0, str(EXP))

import accuracy  # noqa: E402
import climb  # noqa: E402
import plot_evolution  # noqa: E402
import variants  # noqa: E402
import walk  # noqa: E402
import walk_trace  # noqa: E402

WALK = ["--genome", "handset", "--velocity", "0.2", "--seconds", "0.5", "--seed", "3"]


def one_line_error(capsys, flag):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag in err[0], err


def test_walk_json_is_equation_2(capsys):
    assert walk.main(WALK + ["--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    out = json.loads(lines[-1])
    assert "stayed up" in lines[1] and not out["fell"]  # the hand-set genome stands 0.5 s
    assert out["seconds_walked"] == pytest.approx(0.5)
    t = out["fitness_terms"]
    assert t["t"] == out["seconds_walked"]
    product = t["t"] / ((1 + t["p"]) * (1 + t["z"]) * (1 + t["x"]) * (1 + t["f"]))
    assert out["fitness"] == pytest.approx(product, rel=1e-5)
    assert 0 < t["f"] < 0.2 and t["p"] > 0  # pushed (one-sided, forward), joints working
    assert all(isinstance(n, int) and n >= 0 for n in out["reflex_fires"])
    assert "reflex pulses" in lines[3]


def test_trace_rows_until_the_end_carrying_a_load(capsys):
    import _common

    from tangojax import genome

    assert walk_trace.main(WALK + ["--every", "0.1", "--load-pct", "50"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    mass_kg = _common.body_mass_kg(genome.handset())
    assert lines[0] == f"torso load 50 % of the body mass ({0.5 * mass_kg:.1f} kg)"
    assert lines[1].strip() == walk_trace.HEADER.strip()
    rows = [r.replace("|", " ").split() for r in lines[2:-1]]
    assert [float(r[0]) for r in rows] == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5])
    assert all(float(r[-5]) >= 0 for r in rows)  # forward target: the push never pulls
    for r in rows[1:]:  # standing on both feet: they carry the loaded weight (±10 %)
        assert float(r[7]) + float(r[8]) == pytest.approx(1.5 * mass_kg * 9.81, rel=0.1)
    assert all(abs(float(x)) <= 100.0 for r in rows for x in r[-4:])  # motor caps, N·m
    assert lines[-1].startswith("stayed up; reflex pulses L ")


def test_plot_evolution(tmp_path, capsys):
    runs = []
    for i, best in enumerate(([0.1, 0.4, 0.9], [0.2, 0.3])):
        d = tmp_path / f"run{i}"
        d.mkdir()
        rows = [
            {"generation": g, "best_fitness": b, "mean_fitness": b / 2} for g, b in enumerate(best)
        ]
        if i == 0:  # a --select-trials run: gen 0's candidates are scored in gen 1
            for r, sel in zip(rows, (None, 0.3, 0.35), strict=True):
                r["selected"] = sel
        (d / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
        runs.append(str(d))
    png = tmp_path / "f.png"
    assert plot_evolution.main(runs + ["--labels", "a", "b", "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plot_evolution.read_metrics(Path(runs[0]))[-1]["best_fitness"] == 0.9
    data = [plot_evolution.read_metrics(Path(r)) for r in runs]
    assert plot_evolution.chain_offsets(data) == [0, 3]  # run b starts after a's gens 0-2
    assert plot_evolution.main(runs + ["--chain", "--out", str(tmp_path / "c.png")]) == 0
    for argv, flag in (
        (runs + ["--labels", "a", "--out", str(tmp_path / "g.png")], "--labels"),
        ([str(tmp_path / "nope"), "--out", str(tmp_path / "g.png")], "runs"),
        (runs + ["--out", str(tmp_path / "no" / "g.png")], "--out"),
    ):
        with pytest.raises(SystemExit) as exc:
            plot_evolution.main(argv)
        assert exc.value.code == 2
        one_line_error(capsys, flag)
    assert not (tmp_path / "g.png").exists()


@pytest.mark.parametrize("bad", ["4", "4/x", "0/6", "4/6/2"])
def test_accuracy_refuses_bad_settings(bad, tmp_path, capsys):
    out = tmp_path / "a.json"
    with pytest.raises(SystemExit) as exc:
        accuracy.main(["--settings", "4/6", bad, "--out", str(out)])
    assert exc.value.code == 2
    one_line_error(capsys, "--settings")
    assert not out.exists()


def test_variant_genes_map_physical_values():
    """--set writes the gene whose phenotype is the given value; hand-set values change nothing."""
    import numpy as np

    from tangojax import body, controller, genome

    g0 = genome.handset()
    np.testing.assert_allclose(genome.apply_set(g0, "w_knee[0]=-2"), g0, atol=1e-6)
    g = genome.apply_set(g0, "w_knee[0]=-1, tau=2, leg_length_m=0.25")
    p = controller.from_genes(g[body.NUM_GENES :])
    assert float(p.w_knee[0]) == pytest.approx(-1.0, abs=1e-5)
    assert float(p.w_knee[1]) == pytest.approx(-3.0, abs=1e-5)  # other entry untouched
    assert np.allclose(np.asarray(p.tau)[list(controller.EVOLVED)], 2.0, rtol=1e-5)
    assert float(body.from_genes(g[: body.NUM_GENES]).leg_length_m) == pytest.approx(0.25)
    names = genome.gene_names()  # physical_value reads back what apply_set wrote
    assert len(names) == g.size and names[0] == body.GENE_TABLE[0][0]
    for name, want in (("w_knee[0]", -1.0), ("tau[HV]", 2.0), ("leg_length_m", 0.25)):
        assert genome.physical_value(g, names.index(name)) == pytest.approx(want, rel=1e-5)
    # tau/gain entries follow controller.EVOLVED (no WIN): gene gain[6] is the AV neuron (index 7)
    g = genome.apply_set(g0, "gain[AV]=2.5")
    np.testing.assert_array_equal(genome.apply_set(g0, "gain[6]=2.5"), g)
    gain = np.asarray(controller.from_genes(g[body.NUM_GENES :]).gain)
    assert gain[controller.AV] == pytest.approx(2.5, rel=1e-5)
    assert np.count_nonzero(g != g0) == 1 and gain[controller.FWD] == pytest.approx(1.0, rel=1e-5)
    assert genome.physical_value(g, names.index("gain[AV]")) == pytest.approx(2.5, rel=1e-5)
    for bad, why in (("w_knee[2]=1", "index 2"), ("w_knee=9", "outside"), ("nope=1", "unknown"),
                     ("w_knee", "NAME=VALUE"), ("gain[WIN]=1", "not an evolved neuron"),
                     ("w_knee[AV]=1", "must be a number")):  # fmt: skip
        with pytest.raises(ValueError, match=why):
            genome.apply_set(g0, bad)


def test_genome_file_round_trips_readable_by_others_and_refuses_a_truncated_one(tmp_path):
    import os

    import numpy as np

    from tangojax import genome

    path = tmp_path / "champ.npz"
    g0 = genome.handset()
    genome.save(str(path), g0, fitness=7.5, eval_knee_pressure="stance")
    genes, meta = genome.load(str(path))
    np.testing.assert_array_equal(genes, g0)
    assert meta == {"fitness": 7.5, "eval_knee_pressure": "stance"}
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
    assert sorted(p.name for p in tmp_path.iterdir()) == ["champ.npz"]  # no temp file left
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ValueError, match="not a readable"):
        genome.load(str(path))


def test_variants_rows_nudges_and_bad_input(capsys):
    import _common
    import numpy as np

    from tangojax import genome

    # one speed: 109 walks fit one CPU sub-batch (sim.CPU_WALK_CHUNK), so one rollout compile
    args = ["--set", "w_hip_torque=0.5", "--velocities", "-0.2", "--seconds", "0.3"]
    assert variants.main(args + ["--nudge", "0.05", "--load-pct", "20", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert [v["set"] for v in out["variants"]] == ["(as given)", "w_hip_torque=0.5"]
    g0 = genome.handset()
    mass_kg = _common.body_mass_kg(g0)
    assert out["load_pct"] == 20
    for v in out["variants"]:  # 0.3 s: everyone still up, carrying 20 % of its own mass
        assert v["seconds_up"] == pytest.approx([0.3])
        assert v["loaded_mass_kg"] == pytest.approx(1.2 * mass_kg, rel=1e-5)
    thigh = next(r for r in out["nudges"] if r["gene"] == "thigh_mass_kg" and r["step"] > 0)
    heavier = np.array(g0)
    heavier[thigh["index"]] += 0.05  # shank and foot masses scale with the thigh's
    assert _common.body_mass_kg(heavier) > mass_kg + 2 * (thigh["value"] - thigh["from"])
    assert thigh["loaded_mass_kg"] == pytest.approx(1.2 * _common.body_mass_kg(heavier), rel=1e-5)
    assert len(out["nudges"]) == int((g0 > 0).sum() + (g0 < 1).sum())  # one step at a bound
    assert {(r["index"], r["step"]) for r in out["nudges"]} >= {(0, 0.05), (0, -0.05)}
    slots = genome.gene_slots()
    for r in out["nudges"]:
        assert genome.gene_names()[r["index"]] == r["gene"]
        assert r["from"] == pytest.approx(genome.physical_value(g0, r["index"]), rel=1e-5)
        moved = np.array(g0)
        moved[r["index"]] = np.clip(moved[r["index"]] + r["step"], 0, 1)
        assert r["value"] == pytest.approx(genome.physical_value(moved, r["index"]), rel=1e-5)
        lo, hi = slots[r["gene"].split("[")[0]][2:4]
        assert min(lo, hi) <= r["value"] <= max(lo, hi)
        assert r["seconds_up"] == pytest.approx([0.3])
    for bad, flag in ((["--set", "w_knee=9"], "--set"), (["--nudge", "1"], "--nudge")):
        with pytest.raises(SystemExit) as e:
            variants.main(bad)
        assert e.value.code == 2
        one_line_error(capsys, flag)


def test_climb_keeps_the_best_nudge_that_loses_no_speed(capsys):
    import numpy as np

    v, loads = climb.conditions([-0.1, 0.1], [150, 200], 0.25)
    assert v == [-0.1, 0.1, 0.25, 0.25] and loads == [0, 0, 150, 200]
    # (variant, condition, trial) seconds up of 4 s walks: row 0 is the current genome
    up = np.array([
        [[4, 4], [4, 4], [2, 3], [1, 1]],  # current: 0.25 of the loads' time at the worst trial
        [[4, 4], [4, 4], [4, 4], [4, 4]],  # best, but the scores say it loses no speed: kept
        [[4, 4], [4, 3], [4, 4], [4, 4]],  # as good loaded, but one unloaded trial shorter
        [[4, 4], [4, 4], [3, 4], [2, 2]],  # better than row 0, worse than row 1
    ], float)  # fmt: skip
    score, speeds = climb.scores(up, 4.0, 2)
    np.testing.assert_allclose(score, [(2 + 0.5 + 0.25) / 4, 1, (1 + 0.75 + 2) / 4, 3.25 / 4])
    np.testing.assert_array_equal(speeds, [[4, 4], [4, 4], [4, 3], [4, 4]])
    assert climb.choose(score, speeds, 3) == 0  # nudge 0 is row 1
    up[1, 0, 1] = 3.9  # row 1 now loses 0.1 s unloaded: refused, row 3 is the best allowed
    score, speeds = climb.scores(up, 4.0, 2)
    assert climb.choose(score, speeds, 3) == 2
    assert climb.choose(score[[0, 2]], speeds[[0, 2]], 1) is None  # loses a speed: none kept
    same = np.repeat(up[:1], 3, axis=0)
    assert climb.choose(*climb.scores(same, 4.0, 2), 2) is None  # no better: stop
    for bad, flag in (
        (["--nudge", "1"], "--nudge"),
        (["--trials", "0"], "--trials"),
        (["--torque-load", "-5"], "--torque-load"),
        (["--combine", "3"], "--combine"),
        (["--speed-tolerance", "0"], "--speed-tolerance"),
        (["--speed-tolerance", "0.3", "--torque-load", "200"], "--speed-tolerance"),
    ):
        with pytest.raises(SystemExit) as e:
            climb.main(["--genome", "handset", "--out", "/nonexistent/x", *bad])
        assert e.value.code == 2
        one_line_error(capsys, flag)


def test_climb_speed_tolerance_scores_the_unloaded_speeds_only():
    import numpy as np

    v = [-0.2, 0.0, 0.1, 0.25]  # three unloaded pushes, then one loaded walk
    # (variant, condition, trial) signed mean m/s of walks up the whole 4 s
    mean_v = np.array([
        [[-0.2, -0.25], [0.05, 0.0], [0.19, 0.13], [0.6, 0.6]],  # +0.1 walked at 0.19: 0.03/0.09
        [[-0.2, -0.26], [0.0, 0.0], [0.10, 0.07], [0.0, 0.0]],  # inside every band
    ])  # fmt: skip
    acc = climb.speed_accuracy(mean_v, v, 3, 0.3)
    np.testing.assert_allclose(acc[0], [[1, 1], [1, 1], [0.03 / 0.09, 1], [1, 1]])  # v = 0: no band
    np.testing.assert_allclose(acc[1], 1.0)  # -0.26 is 0.06 off -0.2: on the band's edge
    np.testing.assert_array_equal(climb.speed_accuracy(mean_v, v, 3, None), 1.0)
    up = np.full((2, 4, 2), 4.0)
    score, speeds = climb.scores(up, 4.0, 3, acc)
    np.testing.assert_allclose(score, [(1 + 1 + 1 / 3 + 1) / 4, 1.0])
    np.testing.assert_array_equal(speeds, 4.0)  # the no-shorter rule still reads seconds up
    assert climb.choose(score, speeds, 1) == 0  # the accurate walker is kept
    assert climb.speed_record(mean_v, 0, 0.3) == {
        "mean_velocity_m_s": pytest.approx([-0.225, 0.025, 0.16, 0.6])
    }
    assert climb.speed_record(mean_v, 0, None) == {}


def test_climb_torque_mode_lowers_the_ratio_only_by_the_loaded_torque():
    import numpy as np

    # (variant, condition, trial): 4 rows, conditions (unloaded 0.1 m/s, 0 %, 200 %), 2 trials
    torque = np.array([[[9, 9], [100, 300], [400, 600]],
                       [[9, 9], [200, 200], [300, 300]],
                       [[9, 9], [200, 200], [200, 200]],
                       [[9, 9], [0, 10], [50, 50]]], float)  # fmt: skip
    dist = np.array([[[1, 1], [1, 2], [2, 2]]] * 4, float)
    dist[3, 1, 0] = 0.001  # hardly moved: that trial, and its mean, count as infinite
    per_m = climb.torque_per_m(torque, dist)
    np.testing.assert_allclose(per_m[:3, 1:], [[125, 250], [150, 150], [150, 100]])
    assert np.isinf(per_m[3, 1])
    pm = per_m[:, 1:]  # (rows, 0 % / 200 %)
    ratio = climb.torque_ratio(pm)
    np.testing.assert_allclose(ratio, [2, 1, 2 / 3, np.inf])  # row 3 stood still unloaded
    up = np.full((4, 3), 4.0)
    # rows 1 and 2 carry the load more cheaply but walk unloaded dearer (150) than the start
    assert climb.torque_ranked(up, ratio, pm, 125.0, 3) == []
    assert climb.torque_census(up, ratio, pm, 125.0, 3) == (
        "of 3 nudges: 3 stay up, 2 of those lower the ratio, 2 also carry cheaper, 0 also "
        "unloaded ≤ the start's; lowest ratio of those up 0.6667"
    )
    assert climb.torque_ranked(up, ratio, pm, 150.0, 3) == [1, 0]  # lowest ratio first
    up[2, 0] = 3.9  # row 2 now falls 0.1 s early in the unloaded walk: row 1 is kept
    assert climb.choose_torque(up, ratio, pm, 150.0, 3) == 0
    up[2, 0] = 4.0
    cheaper_unloaded = pm.copy()
    cheaper_unloaded[2] = [40, 240]  # ratio 6: loaded 4 % cheaper, but the ratio rises
    assert climb.torque_ranked(up, climb.torque_ratio(cheaper_unloaded), cheaper_unloaded, 150.0,
                               3) == [0]  # fmt: skip
    barely = np.array([[125, 250], [125, 249.9]])  # 0.04 % cheaper loaded: below min_gain
    assert climb.choose_torque(up[:2], climb.torque_ratio(barely), barely, 125.0, 1) is None
    assert climb.torque_record(pm, 1) == {
        "torque_ratio": 1.0,
        "torque_per_m_0_pct": 150.0,
        "torque_per_m_load_pct": 150.0,
    }
    assert climb.torque_record(None, 1) == {}
    # --combine: the best nudges applied together, a gene's second nudge skipped
    nudges = [(0, -0.1), (1, 0.1), (0, 0.1), (2, 0.1)]
    picked, rows = climb.stacks(np.full(3, 0.5), nudges, [2, 0, 1, 3], 3)
    assert picked == [2, 1, 3]
    np.testing.assert_allclose(rows, [[0.6, 0.6, 0.5], [0.6, 0.6, 0.6]])
    assert climb.stacks(np.full(3, 0.5), nudges, [2], 3) == ([2], [])
