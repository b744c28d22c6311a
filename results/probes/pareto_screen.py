"""Session 25 probe: the carriers of a pop_load_screen walked at the push speeds they lose.

Sessions 20-24 screened a run's population for its cheapest 200 % carrier and then walked only
the best one or two through velocity.py, which fell at -0.25 or -0.3 m/s each time. This walks
EVERY carrier of a screen (covered 60 m at every load) at --speeds for --seconds with --trials
keys of --seed (kept apart from velocity.py's seed 0, so that test stays unseen), in one batched
call per run, and prints the carriers that never fell ranked by their screen ratio: the front
of torque ratio against falls that a champion has to come from.

    python results/probes/pareto_screen.py runs/cpu49=results/probes/pop_load_screen_a49.json

Each RUN=SCREEN pair is a run folder and the pop_load_screen.py JSON written for it (the
genome indices refer to the run's latest population, which must be the one screened). Saves
the --top clean carriers as RUN/pareto_<index>.npz and writes --out (JSON).
"""

import argparse
import json
import sys
from pathlib import Path

import jax
import numpy as np
from _run import latest_population, save_genome, speed_grid

p = argparse.ArgumentParser()
p.add_argument("pairs", nargs="+", metavar="RUN=SCREEN")
p.add_argument("--speeds", type=float, nargs="+", default=[-0.3, -0.25, -0.1, 0.1, 0.25, 0.3])
p.add_argument("--trials", type=int, default=3)
p.add_argument("--seconds", type=float, default=20.0)
p.add_argument("--seed", type=int, default=9)
p.add_argument("--measure", choices=["ratio", "cap_ratio"], default="ratio")
p.add_argument("--top", type=int, default=4)
p.add_argument("--out", default=str(Path(__file__).with_name("pareto_screen.json")))
a = p.parse_args()
if a.trials < 1 or a.seconds <= 0:
    sys.exit("pareto_screen.py: --trials must be >= 1 and --seconds > 0")
keys = jax.random.split(jax.random.PRNGKey(a.seed), a.trials)  # (trials, 2)
speeds = np.asarray(a.speeds, np.float32)
report = {"command": "python results/probes/pareto_screen.py " + " ".join(sys.argv[1:]),
          "seed": a.seed, "trials": a.trials, "seconds": a.seconds, "speeds_m_s": a.speeds,
          "measure": a.measure, "runs": {}}  # fmt: skip
for pair in a.pairs:
    run_s, _, screen_s = pair.partition("=")
    if not screen_s:
        sys.exit(f"pareto_screen.py: '{pair}' is not RUN=SCREEN")
    run = Path(run_s)
    scr = json.loads(Path(screen_s).read_text())["runs"]
    gen, pop, _, meta = latest_population(run)
    if run_s not in scr and len(scr) != 1:
        sys.exit(f"pareto_screen.py: {screen_s} screened {sorted(scr)}, not {run_s}")
    entry = scr.get(run_s) or next(iter(scr.values()))  # one run screened under another path
    if entry["generation"] != gen or entry["genomes"] != len(pop):
        sys.exit(f"pareto_screen.py: {screen_s} screened generation {entry['generation']}, "
                 f"{run} is at {gen}")  # fmt: skip
    idx = np.asarray(entry["ranked"], int)  # the carriers, cheapest first
    rows = {r["index"]: r for r in entry["rows"]}
    n, s, t = len(idx), len(speeds), a.trials
    fell, res, wall = speed_grid(a.seconds, meta, pop[idx], speeds, keys)
    up_s = np.asarray(res.seconds_walked).reshape(n, s, t)
    v = np.asarray(res.distance_m).reshape(n, s, t) / np.maximum(up_s, 1e-9)
    falls = fell.sum(axis=(1, 2))
    out_rows = []
    for j, i in enumerate(idx):
        r = rows[int(i)]
        out_rows.append({"index": int(i), "ratio": r["ratio"], "cap_ratio": r["cap_ratio"],
                         "falls": int(falls[j]),
                         "falls_by_speed": fell[j].sum(axis=1).tolist(),
                         "mean_speed_m_s": v[j].mean(axis=1).tolist(),
                         "min_seconds_up": up_s[j].min(axis=1).tolist()})  # fmt: skip
    clean = [r for r in out_rows if r["falls"] == 0]
    clean.sort(key=lambda r: r[a.measure])
    report["runs"][run_s] = {"generation": gen, "carriers": n, "walks": int(n * s * t),
                             "wall_s": wall, "clean": [r["index"] for r in clean],
                             "rows": out_rows}  # fmt: skip
    print(f"{run} generation {gen}: {n} carriers × {s} speeds × {t} keys × {a.seconds:g} s "
          f"in {wall:.0f} s; {len(clean)} never fell")  # fmt: skip
    for r in out_rows[:8]:
        print(f"  #{r['index']:3d} ratio {r['ratio']:.3f} cap {r['cap_ratio']:.3f} "
              f"falls by speed {r['falls_by_speed']}")  # fmt: skip
    for r in clean[: a.top]:
        print(f"  clean #{r['index']:3d}: ratio {r['ratio']:.3f}, cap ratio {r['cap_ratio']:.3f}")
        save_genome(run / f"pareto_{r['index']}.npz", pop[r["index"]], meta,
                    screened_from=f"{run} generation {gen} #{r['index']}")  # fmt: skip
Path(a.out).write_text(json.dumps(report, indent=1))
print(f"wrote {a.out}")
