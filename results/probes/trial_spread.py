"""Session 48 probe: do a run's heavy trials rank its population? Every --every-th member of the
run's latest population walks the run's fixed selection trials (one batched call), and each trial
is reported by its load: how many members stay up the whole trial, and how far apart the members'
scores lie (the spread that selection can rank on).

    python results/probes/trial_spread.py runs/g25 --every 2 \
        --out results/probes/trial_spread_g25.json  # 50 members, ~10 min on the 2-core CPU
    python results/probes/trial_spread.py runs/cpu79 --max-load-pct 170  # A79's at 170 %
    python results/probes/trial_spread.py runs/g28 --heavy-load-pct 185  # G28's next step

Per load band (% of each member's unloaded body mass) it prints the member-trials, the share
that stayed up for the trial's full length in both directions (and forward alone, which is
what a trial scored forward asks; session 49), the mean seconds up, and the
members' score spread: the mean over the band's trials of the across-member standard deviation
of equation (2) (both walks combined as the run combines them, tangojax.fitness.trial_scores).
It also gives the correlation over members between their mean score in the band and their
selection score, i.e. how much the band decides the ranking. The fast (unloaded) trials and
the heavy ones (--heavy-trials, scored by --heavy-direction-score) are bands of their own; the
seconds up are given for the worse walk and for each direction (session 48's first runs on G25
and G26, which have no heavy band or score both walks by the worse, gave only the worse).
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from _run import latest_population, selection_walks

from tangojax import fitness, trials


def band_rows(per_trial, seconds, bad, load_pct, fast, heavy, score, edges):
    """One row per non-empty band: "fast", "heavy", then the other trials by the load edges (%).

    per_trial (members, trials) equation (2) per trial; seconds and bad (members, trials, 2),
    the walks' seconds up and fell-or-diverged; load_pct (trials,); fast, heavy (trials,) bool;
    score (members,) the selection score."""
    up_full = (~bad).all(axis=-1)  # (members, trials): up to the trial's end both ways
    bands = [("fast", fast), ("heavy", heavy)] + [
        (f"{lo:.0f}-{hi:.0f} %", ~fast & ~heavy & (load_pct >= lo) & (load_pct < hi))
        for lo, hi in zip(edges[:-1], edges[1:], strict=True)
    ]
    rows = []
    for name, cols in bands:
        if not cols.any():
            continue
        band_score = per_trial[:, cols].mean(axis=1)
        spread = band_score.std() > 0 and np.std(score) > 0
        corr = float(np.corrcoef(band_score, score)[0, 1]) if spread else float("nan")
        rows.append({"band": name, "trials": int(cols.sum()),
                     "member_trials": int(per_trial.shape[0] * cols.sum()),
                     "up_full_share": float(up_full[:, cols].mean()),
                     # the forward walk alone: what a trial scored forward (Fig. 6's) asks
                     "up_full_forward_share": float((~bad[:, cols, 0]).mean()),
                     "mean_seconds_up": float(seconds[:, cols].min(axis=-1).mean()),  # worse
                     "mean_seconds_up_forward": float(seconds[:, cols, 0].mean()),
                     "mean_seconds_up_backward": float(seconds[:, cols, 1].mean()),
                     "score_sd": float(per_trial[:, cols].std(axis=0).mean()),
                     "score_mean": float(per_trial[:, cols].mean()),
                     "corr_with_selection_score": corr})  # fmt: skip
    return rows


def parse(argv):
    p = argparse.ArgumentParser(prog="trial_spread.py")
    p.add_argument("run")
    p.add_argument("--every", type=int, default=1, help="walk every N-th member (default 1: all)")
    p.add_argument("--bands", type=float, nargs="+", default=[0, 50, 100, 150, 200.01],
                   help="load band edges in %% of the unloaded body mass")  # fmt: skip
    p.add_argument("--max-load-pct", type=float, default=None,
                   help="walk the run's selection keys with its loads scaled to this top load "
                   "(its heavy trials carry exactly this unless the run sets --heavy-load-pct; "
                   "default: the run's own)")  # fmt: skip
    p.add_argument("--heavy-load-pct", type=float, default=None,
                   help="the heavy trials carry this instead (the next step of a staircase; "
                   "default: the run's own)")  # fmt: skip
    p.add_argument("--out", default="")
    a = p.parse_args(argv)
    for flag in ("max_load_pct", "heavy_load_pct"):
        v = getattr(a, flag)
        if v is not None and not 0 < v <= 1000:
            name = "--" + flag.replace("_", "-")
            p.exit(2, f"trial_spread.py: {name} must be in (0, 1000], got {v}\n")
    if a.every < 1:
        p.exit(2, "trial_spread.py: --every must be >= 1\n")
    if len(a.bands) < 2 or any(hi <= lo for lo, hi in zip(a.bands[:-1], a.bands[1:], strict=True)):
        p.exit(2, f"trial_spread.py: --bands must be at least two rising edges, got {a.bands}\n")
    return a


def main(argv=None):
    a = parse(argv)
    run = Path(a.run)
    config = json.loads((run / "config.json").read_text())
    if a.heavy_load_pct is not None and not config["eval"].get("heavy_trials"):
        sys.exit(f"trial_spread.py: --heavy-load-pct: {run} has no heavy trials")
    gen, pop, _, _ = latest_population(run)
    genes = pop[:: a.every]
    over = {k: v for k in ("max_load_pct", "heavy_load_pct") if (v := getattr(a, k)) is not None}
    cfg, key, score, res, wall = selection_walks(run, genes, **over)
    n = len(genes)
    per_trial = np.asarray(fitness.trial_scores(res, cfg))  # (n, trials)
    t = np.asarray(res.seconds_walked)  # (n, trials, 2) s
    bad = np.asarray(res.fell) | np.asarray(res.diverged)
    unloaded_kg = np.asarray(res.body_mass_kg - res.load_kg)
    load_pct = np.asarray(res.load_kg)[..., 0] / unloaded_kg[..., 0] * 100.0  # (n, trials)
    fast = np.asarray(trials.fast_trials_mask(cfg))  # (trials,) bool, all False without them
    heavy = np.asarray(trials.heavy_trials_mask(cfg))
    print(f"{run} generation {gen}: {n} members x {cfg.trials} selection trials "
          f"({int(fast.sum())} fast, {int(heavy.sum())} heavy at {cfg.heavy_pct():g} %, scored "
          f"{cfg.heavy_direction_score or cfg.direction_score}), {wall:.0f} s")  # fmt: skip
    print("band            trials  member-trials  up full (fwd)  mean t s (worse fwd bwd)"
          "  score sd  corr")  # fmt: skip
    rows = band_rows(per_trial, t, bad, load_pct[0], fast, heavy, np.asarray(score), a.bands)
    for row in rows:
        print(f"{row['band']:14s}  {row['trials']:6d}  {row['member_trials']:13d}  "
              f"{row['up_full_share']:7.2f} ({row['up_full_forward_share']:4.2f})  "
              f"{row['mean_seconds_up']:8.1f} "
              f"{row['mean_seconds_up_forward']:5.1f} {row['mean_seconds_up_backward']:5.1f}  "
              f"     {row['score_sd']:8.2f}  "
              f"{row['corr_with_selection_score']:5.2f}")  # fmt: skip
    if a.out:
        Path(a.out).write_text(json.dumps({
            "command": "python results/probes/trial_spread.py " + " ".join(sys.argv[1:]),
            "generation": gen, "members": n, "wall_s": wall,
            "trial_load_pct_member0": load_pct[0].round(1).tolist(),
            "selection_score": np.asarray(score).tolist(), "bands": rows}, indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
