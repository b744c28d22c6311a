"""The §5 figure scripts at tiny sizes, in-process: JSON consistent with the inputs, figures
written, bad input refused. Every script runs through `_common.run_batch` with the same SimConfig
and batch bucket, so the whole file compiles the MJX rollout ONCE (≈ 40–60 s on a busy CPU)."""

import json
import sys
from pathlib import Path

import imageio.v3 as iio
import jax
import numpy as np
import pytest

EXP = Path(__file__).resolve().parents[1] / "experiments"
sys.path.insert(0, str(EXP))

import _common as C  # noqa: E402
import gait  # noqa: E402
import load  # noqa: E402
import noise  # noqa: E402
import report  # noqa: E402
import velocity  # noqa: E402

from tangojax import genome, sim  # noqa: E402

SECONDS = 0.5
SEED = 3
TINY = ["--genome", "handset", "--seconds", str(SECONDS), "--seed", str(SEED)]
CFG = C.sim_config(SECONDS)
GENES = genome.handset()
# one worker for the whole file under `-n 2` (pyproject's --dist loadgroup): test_report reads the
# JSON the script tests write, and the file's one rollout compile is not paid twice
pytestmark = pytest.mark.xdist_group("experiments")


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    return tmp_path_factory.mktemp("results")


def read(folder, name):
    return json.loads((Path(folder) / f"{name}.json").read_text())


def plain_walks(specs):
    """Plain pushed walks [(target m/s, trial)], built directly with `sim.scenario`."""
    keys = C.trial_keys(SEED, max(t for _, t in specs) + 1)
    scs = [sim.scenario(GENES, keys[t], v, duration_s=CFG.seconds) for v, t in specs]
    res, _ = C.run_batch(CFG, jax.tree.map(lambda *a: np.stack(a), *scs))
    return res


def same_walk(summary: dict, res, i: int):
    """A JSON walk is bit-identical to walk i of `res` (float32 round-trips exactly via JSON)."""
    for k in ("seconds_walked", "distance_m", "torque_integral_nms", "mechanical_work_j"):
        assert summary[k] == float(getattr(res, k)[i]), k
    assert summary["steps_forward"] == res.steps_forward[i]
    assert summary["steps_backward"] == res.steps_backward[i]


def test_velocity(out):
    argv = TINY + ["--trials", "2", "--velocities=-0.2,0.1,0.3", "--timing", "0.1,0.25"]
    assert velocity.main(argv + ["--out", str(out)]) == 0
    d = read(out, "velocity")
    assert [c["desired_m_s"] for c in d["sweep"]] == [-0.2, 0.1, 0.3]
    assert [t["desired_m_s"] for t in d["timing"]] == [0.1, 0.25]
    assert d["seconds"] == pytest.approx(SECONDS) and d["trials"] == 2
    for c in d["sweep"]:
        assert len(c["walks"]) == 2
        absv = [abs(w["mean_velocity_m_s"]) for w in c["walks"]]
        assert c["mean_abs_actual_m_s"] == pytest.approx(np.mean(absv))
    for t in d["timing"]:
        for foot in t["feet"].values():
            assert 0.0 <= foot["duty_factor"] <= 1.0
            for a, b in foot["contact_intervals_s"]:
                assert -1e-6 <= a < b <= SECONDS + 1e-6
    ref = plain_walks([(0.1, 1), (-0.2, 0)])
    same_walk(d["sweep"][1]["walks"][1], ref, 0)
    same_walk(d["sweep"][0]["walks"][0], ref, 1)
    assert (out / "velocity.png").stat().st_size > 10_000


def test_gait(out):
    argv = TINY + ["--trials", "2", "--velocity", "0.15", "--snapshots", "3", "--fps", "10"]
    assert gait.main(argv + ["--out", str(out)]) == 0
    d = read(out, "gait")
    for name, sign in (("forward", 1), ("backward", -1)):
        walks = d["walks"][name]
        assert [w["target_velocity_m_s"] for w in walks] == [pytest.approx(sign * 0.15)] * 2
        shown = d["shown"][name]["trial"]
        assert walks[shown]["seconds_walked"] == max(w["seconds_walked"] for w in walks)
    assert d["gif"]["frames"] == 5  # 0.5 s at 10 fps
    assert iio.imread(out / "gait.gif", index=None).shape[0] == 5
    assert (out / "gait.png").stat().st_size > 10_000
    same_walk(d["walks"]["backward"][0], plain_walks([(-0.15, 0)]), 0)


def test_noise_one_batched_call(out, monkeypatch):
    real_runner, calls = C.runner, []

    def counting(cfg):
        f = real_runner(cfg)

        def run(sc):
            calls.append(sc.key.shape[0])
            return f(sc)

        return run

    monkeypatch.setattr(C, "runner", counting)
    argv = TINY + ["--trials", "1", "--kinds", "internal,external", "--cap", "1"]
    assert noise.main(argv + ["--out", str(out)]) == 0
    monkeypatch.undo()
    assert calls == [C.bucket(2 * 11)]  # ONE launch carried every kind × level × trial
    assert noise.make_sweep(CFG) is C.runner(CFG)
    assert noise.make_sweep(CFG)._cache_size() == 1  # … and one compilation served the file

    d = read(out, "noise")
    assert d["levels_pct"] == [float(e) for e in range(0, 51, 5)] and d["cap"] == 1
    for c in d["curves"].values():
        raw, capped = np.array(c["steps_forward"]), np.array(c["steps_capped"])
        assert capped.shape == (11, 1)
        assert np.array_equal(capped, np.minimum(raw, 1)) and capped.max() <= 1
        assert np.allclose(c["mean_steps_capped"], capped.mean(axis=1))
    ref = plain_walks([(0.2, 0)])  # e = 0 is the unperturbed walk with the same key / target
    for c in d["curves"].values():  # bit-identical
        assert c["seconds_walked"][0][0] == float(ref.seconds_walked[0])
        assert c["distance_m"][0][0] == float(ref.distance_m[0])
        assert c["steps_forward"][0][0] == ref.steps_forward[0]
    assert (out / "noise.png").stat().st_size > 10_000


def test_load(out):
    argv = TINY + ["--walks", "3", "--distance", "1.0", "--velocity", "0.25"]
    assert load.main(argv + ["--out", str(out)]) == 0
    d = read(out, "load")
    assert [r["load_pct"] for r in d["loads"]] == [0.0, 100.0, 200.0]
    assert d["push_point"] == "com"  # the handset genome records none
    assert d["loads"][2]["load_kg"] == pytest.approx(2 * d["body_mass_kg"], rel=1e-6)
    assert d["torso_mass_kg"] == pytest.approx(32.0, abs=0.01)  # nominal body: 42 kg, 32 torso
    assert d["body_mass_kg"] == pytest.approx(42.0, abs=0.3)
    same_walk(d["loads"][0]["walks"][0], plain_walks([(0.25, 0)]), 0)  # 0 % = unloaded walk
    for r in d["loads"]:
        w = r["walks"][0]
        if w["covered_distance"]:
            assert w["torque_over_distance_nms"] == w["torque_integral_nms"]
        elif w["distance_m"] >= load.MIN_DISTANCE_M:
            scaled = w["torque_integral_nms"] / w["distance_m"] * 1.0
            assert w["torque_over_distance_nms"] == pytest.approx(scaled)
        else:
            assert w["torque_over_distance_nms"] is None
        assert w["normalised_per_m"] == (not w["covered_distance"])
        j, t = w["torque_by_joint_over_distance_nms"], w["torque_over_distance_nms"]
        # the joints (both legs each) add up to the total, scaled alike; with these 0.5 s walks
        # (< MIN_DISTANCE_M) both are null, and the next test works the split by hand
        if t is not None:
            assert sum(j.values()) == pytest.approx(t, rel=1e-5)
            raw = w["torque_by_joint_nms"]
            assert j["knee"] / t == pytest.approx((raw[1] + raw[4]) / sum(raw), rel=1e-5)
    s = d["summary"]
    a, b = d["loads"][0]["torque_over_distance_nms"], d["loads"][-1]["torque_over_distance_nms"]
    assert s["torque_ratio_max_vs_0"] == (None if a is None or b is None else pytest.approx(b / a))
    a, b = (d["loads"][k]["torque_cap_over_distance_nms"] for k in (0, -1))
    assert s["torque_cap_ratio_max_vs_0"] == (None if a is None or b is None
                                              else pytest.approx(b / a))  # fmt: skip
    assert (out / "load.png").stat().st_size > 10_000


def fake_results(**cols):
    """A host Result batch of 3 walks: every field zero but those given (each of length 3)."""
    shapes = {"torque_by_joint_nms": (3, 6), "reflex_fires": (3, 2)}
    base = {f: np.zeros(shapes.get(f, (3,))) for f in sim.Result.__dataclass_fields__}
    base.update({k: np.asarray(v, float) for k, v in cols.items()})
    base["fell"], base["diverged"] = base["fell"].astype(bool), base["diverged"].astype(bool)
    return sim.Result(**base)


def test_load_splits_each_walk_by_joint_with_its_total():
    """The tiny walks of test_load stop short of MIN_DISTANCE_M, so their split is null: here
    three walks of known totals over 1 m: one covers it (as walked), one falls at 0.8 m
    (× 1 / 0.8 m), one falls at 0.2 m (null)."""
    by_joint = np.array([[1, 10, 5, 2, 12, 6]] * 3, float)  # hip knee ankle left, then right
    r = fake_results(distance_m=[1.0, 0.8, 0.2], fell=[0, 1, 1], torque_integral_nms=[36] * 3,
                     torque_by_joint_nms=by_joint, mechanical_work_j=[8] * 3,
                     torque_cap_integral_nms=[50] * 3)  # fmt: skip
    rows = [load.walk_row(r, i, 1.0) for i in range(3)]
    assert rows[0]["torque_by_joint_over_distance_nms"] == {"hip": 3, "knee": 22, "ankle": 11}
    assert rows[0]["torque_over_distance_nms"] == 36 and rows[0]["covered_distance"]
    split = rows[1]["torque_by_joint_over_distance_nms"]
    assert split == pytest.approx({"hip": 3 / 0.8, "knee": 22 / 0.8, "ankle": 11 / 0.8})
    assert rows[1]["torque_over_distance_nms"] == pytest.approx(sum(split.values()))
    assert rows[1]["work_over_distance_j"] == pytest.approx(8 / 0.8)
    assert rows[0]["torque_cap_over_distance_nms"] == 50  # the cap is scaled as the torque is
    assert rows[1]["torque_cap_over_distance_nms"] == pytest.approx(50 / 0.8)
    assert rows[2]["torque_cap_over_distance_nms"] is None
    assert rows[2]["torque_by_joint_over_distance_nms"] is None
    assert rows[2]["torque_over_distance_nms"] is None
    means = load.joint_means(rows)  # the null walk drops out of the mean
    assert means == pytest.approx({"hip": 3.375, "knee": 24.75, "ankle": 12.375})
    level = lambda js: {"torque_by_joint_over_distance_nms": js}  # noqa: E731
    ratios = load.joint_ratios(level(split), level(means))
    assert ratios == pytest.approx({"hip": 0.9, "knee": 0.9, "ankle": 0.9})
    assert load.joint_ratios(level(None), level(means)) is None
    # REPORT's row from the same numbers; none without the split (a load.json before session 14)
    first, last = level(rows[0]["torque_by_joint_over_distance_nms"]), level(means)
    last["load_pct"] = 200.0
    s = {"torque_by_joint_ratio_max_vs_0": load.joint_ratios(first, last)}
    [(name, paper, cell)] = report.joint_rows(s, first, last)
    assert name == "torque by joint (both legs), 0 → 200 %" and paper == "—"
    assert cell.startswith("hip 3 → 3 N·m·s (1.12") and "knee 22 → 25 N·m·s" in cell
    assert report.joint_rows({}, first, last) == []


def test_velocity_row_counts_the_falls_at_the_targets_apart():
    """REPORT's Fig. 4 row: the sweep's fall share, then #10's speeds (0, ±0.1–0.3) apart."""
    walk = lambda fell: {"fell": fell}  # noqa: E731
    falls = {-0.4: 2, -0.3: 1, 0.0: 0, 0.05: 3, 0.2: 0}
    sweep = [
        {"desired_m_s": v, "walks": [walk(i < n) for i in range(4)], "mean_abs_actual_m_s": abs(v),
         "mean_push_force_n": 10.0}
        for v, n in falls.items()
    ]  # fmt: skip
    d = {"sweep": sweep, "summary": {"rms_abs_velocity_error_m_s": 0.0, "fell_fraction": 0.3},
         "timing": []}  # fmt: skip
    cell = report.velocity_rows(d)[0][2]
    assert "-0.3→0.30, +0.2→0.20;" in cell  # only #10's pushes are listed
    assert "fell 30 % of the walks over -0.4…+0.2 m/s, 1 of 12 at 0 and ±0.1–0.3" in cell
    assert "falls at -0.4 (2/4), -0.3 (1/4), +0.05 (3/4); mean push 10 N" in cell
    sweep[1]["walks"] = [walk(False)] * 4
    assert "0 of 12 at 0" in report.fall_note(sweep)


def test_load_resumes_a_run(tmp_path):
    """--run: continue a tango.py run (sphere problem, walk-sized genome), walk its champion."""
    import tango

    from tangojax import checkpoint

    run = tmp_path / "run"
    tiny_ga = ["--problem", "sphere", "--genes", str(sim.NUM_GENES), "--islands", "1", "--pop",
               "4", "--chunk", "1", "--checkpoint-every", "1", "--no-progress"]  # fmt: skip
    assert tango.main(tiny_ga + ["--generations", "2", "--out", str(run)]) == 0
    res = tmp_path / "res"
    argv = [
        "--run",
        str(run),
        "--extra-generations",
        "1",
        "--seconds",
        str(SECONDS),
        "--walks",
        "2",
    ]
    assert load.main(argv + ["--out", str(res)]) == 0
    assert checkpoint.latest_generation(run / "checkpoints") == 3
    d = read(res, "load")
    assert d["evolution"]["from_generation"] == 2 and d["evolution"]["to_generation"] == 3
    assert d["genome"] == str(run / "champion.npz")


def test_resume_argv():
    saved = ["--pop", "10", "--out", "runs/x", "--generations", "800", "--force", "--seed=3",
             "--out=elsewhere", "--generations=5"]  # fmt: skip
    assert load.resume_argv(saved, "runs/y", 1000) == [
        "--pop", "10", "--seed=3", "--out", "runs/y", "--resume", "--generations", "1000"
    ]  # fmt: skip


def test_report(out):
    if not all((out / f"{n}.json").is_file() for n in ("velocity", "gait", "noise", "load")):
        pytest.skip("needs the JSON files of the script tests above (run the whole file)")
    assert report.main(["--out", str(out)]) == 0
    text = (out / "REPORT.md").read_text()
    for name in ("velocity", "gait", "noise", "load"):
        assert f"![{name}.png]({name}.png)" in text
        assert read(out, name)["command"] in text
    assert "![gait.gif](gait.gif)" in text
    for paper in ("93", "193 kg·m", "292 kg·m", "1.51 (+51 %)", "42 kg / 32 kg"):
        assert paper in text
    split = read(out, "load")["loads"][0]["torque_by_joint_over_distance_nms"]
    if split is not None:  # null for test_load's short walks: see test_load_splits_each_walk_…
        assert "torque by joint (both legs), 0 → 200 %" in text
        assert f"knee {split['knee']:.0f} →" in text


BAD = [
    (velocity, ["--trials", "0"], "--trials"),
    (velocity, ["--velocities", "a,b"], "--velocities"),
    (velocity, ["--seconds", "0.001"], "--seconds"),
    (gait, ["--genome", "no/such.npz"], "--genome"),
    (gait, ["--velocity", "-0.2"], "--velocity"),
    (noise, ["--kinds", "internal,wind"], "--kinds"),
    (noise, ["--seconds", "-1"], "--seconds"),
    (noise, ["--levels", "-5,10"], "--levels"),
    (load, ["--run", "no/such/run"], "--run"),
    (load, ["--walks", "0"], "--walks"),
    (load, ["--push-point", "toe"], "--push-point"),
]


@pytest.mark.parametrize("mod,extra,flag", BAD, ids=[f"{m.PROG}{e}" for m, e, _ in BAD])
def test_bad_input_refused(mod, extra, flag, tmp_path, capsys):
    target = tmp_path / "never"
    argv = ["--genome", "handset", "--seconds", "0.5"]
    if mod is load and "--run" in extra:
        argv = argv[2:]
    with pytest.raises(SystemExit) as exc:
        mod.main(argv + extra + ["--out", str(target)])
    assert exc.value.code != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag in err[0], err
    assert not target.exists()


def test_bad_out_and_missing_genome_refused(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("keep")
    for mod, argv, flag in (
        (noise, TINY + ["--out", str(afile)], "--out"),
        (load, ["--out", str(tmp_path / "x")], "--genome"),
        (load, TINY + ["--run", str(tmp_path), "--out", str(tmp_path / "x")], "--run"),
        (report, ["--out", str(tmp_path / "missing")], "--out"),
    ):
        with pytest.raises(SystemExit) as exc:
            mod.main(argv)
        assert exc.value.code != 0
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and flag in err[0], err
    assert afile.read_text() == "keep" and not (tmp_path / "x").exists()
