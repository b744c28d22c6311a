"""Session 16 probe: every genome of a run's latest population walked over Fig. 6's course
unloaded and with a heavy load, to find carriers the champion's selection passed over. §5.3
evaluates "the population of machines", not only the fittest one.

    python results/probes/pop_load_screen.py runs/g6 runs/g7 --seed 9 --loads 0 200

Each genome walks once per load (key split(--seed)[0], kept apart from load.py's seed 0 so the
test stays unseen), pushed to 0.25 m/s for 240 s (60 m), as `experiments/load.py` walks, in one
batched call per run with the run's own wiring (its champion.npz's eval_* settings). Prints, per
run, the genomes that covered the distance (±2 %) at every load, ranked by their torque-per-metre
ratio of the heaviest load over 0 %; saves the --top of them as RUN/screen_<index>.npz (for
load.py and velocity.py) and writes pop_load_screen.json beside this file (--out to change).
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments"))

import load as L  # noqa: E402
from _run import latest_population, load_course, per_metre, save_genome, screen_key  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("runs", nargs="+")
p.add_argument("--seed", type=int, default=9)
p.add_argument("--loads", type=float, nargs="+", default=[0.0, 200.0])
p.add_argument("--velocity", type=float, default=0.25)
p.add_argument("--distance", type=float, default=60.0)
p.add_argument("--top", type=int, default=8)
p.add_argument("--out", default=str(Path(__file__).with_name("pop_load_screen.json")))
a = p.parse_args()
seconds = a.distance / a.velocity
key = screen_key(a.seed)
report = {"command": "python results/probes/pop_load_screen.py " + " ".join(sys.argv[1:]),
          "seed": a.seed, "loads_pct": a.loads, "seconds": seconds, "runs": {}}  # fmt: skip
for run in map(Path, a.runs):
    gen, pop, ga_cfg, meta = latest_population(run)  # pop: (islands · pop, genes)
    body_kg = np.array([L.C.body_mass_kg(g) for g in pop])
    n, k = len(pop), len(a.loads)
    dist, per_m, covered, res, wall = load_course(meta, pop, a.loads, key, a.distance, a.velocity)
    fell = np.asarray(res.fell).reshape(n, k)
    ratio = per_m[:, -1] / per_m[:, 0]
    # the same walks priced by the motors' cap (sim.Result.torque_cap_integral_nms, session 23)
    cap_m = per_metre(res.torque_cap_integral_nms, dist)
    cap_ratio = cap_m[:, -1] / cap_m[:, 0]
    up = covered.all(axis=1)
    order = [int(i) for i in np.argsort(np.where(up, ratio, np.inf)) if up[i]]
    rows = [{"index": i, "island": i // ga_cfg.pop, "member": i % ga_cfg.pop,
             "body_mass_kg": float(body_kg[i]), "distance_m": dist[i].tolist(),
             "fell": fell[i].tolist(), "torque_per_m": per_m[i].tolist(),
             "ratio": float(ratio[i]), "cap_per_m": cap_m[i].tolist(),
             "cap_ratio": float(cap_ratio[i])} for i in range(n)]  # fmt: skip
    report["runs"][str(run)] = {"generation": gen, "genomes": n, "wall_s": wall,
                                "covered_at_every_load": int(up.sum()), "ranked": order,
                                "rows": rows}  # fmt: skip
    print(
        f"{run} generation {gen}: {n} genomes × {k} loads × {seconds:g} s in {wall:.0f} s; "
        f"{int(up.sum())} cover {a.distance:g} m at every load"
    )
    for i in order[: a.top]:
        print(
            f"  #{i:3d} (island {i // ga_cfg.pop}): ratio {ratio[i]:.3f}, torque/m "
            f"{per_m[i, 0]:.1f} → {per_m[i, -1]:.1f}, {dist[i, -1]:.1f} m at {a.loads[-1]:g} %; "
            f"cap ratio {cap_ratio[i]:.3f}"
        )
    if up.any():
        best = int(np.argmin(np.where(up, cap_ratio, np.inf)))
        print(f"  lowest cap ratio among the carriers: #{best} {cap_ratio[best]:.3f} "
              f"(torque ratio {ratio[best]:.3f})")  # fmt: skip
    for i in order[: a.top]:  # the genome files, for load.py and velocity.py
        save_genome(run / f"screen_{i}.npz", pop[i], meta,
                    screened_from=f"{run} generation {gen} #{i}")  # fmt: skip
Path(a.out).write_text(json.dumps(report, indent=1))
print(f"wrote {a.out}")
