"""Session 18 probe: do a run's genomes survive the first steps at every load of Fig. 6?

    python results/probes/start_screen.py runs/cpu39 --genomes results/champion.npz --seeds 9 11 13

Session 18 found that A39's carriers fall in load.py only in the first 2.2-3.3 s (0.8-1.1 m),
at loads scattered between 32 and 189 %, and walk 60 m at the loads around them. This walks
every genome of the run's latest population (and the --genomes files) at 21 loads, 0-200 % in
steps of 10, pushed to 0.25 m/s for --seconds, once per key split(seed)[0] of each --seeds (kept
apart from load.py's seed 0, so the test stays unseen), in one batched call with the run's wiring
(its champion.npz's eval_* settings). Prints the genomes that never fell, and per genome the
loads it fell at; writes start_screen.json beside this file (--out to change).
"""

import argparse
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments"))

import load as L  # noqa: E402
from _run import latest_population, walks  # noqa: E402

from tangojax import genome  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("run")
p.add_argument("--genomes", nargs="*", default=[], help="extra genome files walked the same way")
p.add_argument("--seeds", type=int, nargs="+", default=[9, 11, 13])
p.add_argument("--loads", type=float, nargs="+", default=[10.0 * i for i in range(21)])
p.add_argument("--velocity", type=float, default=0.25)
p.add_argument("--seconds", type=float, default=8.0)
p.add_argument("--out", default=str(Path(__file__).with_name("start_screen.json")))
a = p.parse_args()
run = Path(a.run)
gen, pop, _, meta = latest_population(run)  # pop: (islands · pop, genes)
names = [f"{run} #{i}" for i in range(len(pop))] + list(a.genomes)
genomes = np.concatenate([pop] + [genome.load(g)[0][None] for g in a.genomes]).astype(np.float32)
n, k, s = len(genomes), len(a.loads), len(a.seeds)
body_kg = np.array([L.C.body_mass_kg(g) for g in genomes])
load_kg = np.asarray(a.loads)[None, :] / 100.0 * body_kg[:, None]  # (genome, load)
keys = jnp.stack([jax.random.split(jax.random.PRNGKey(sd), 1)[0] for sd in a.seeds])
g_idx, l_idx, s_idx = (x.reshape(-1) for x in np.meshgrid(np.arange(n), np.arange(k),
                                                          np.arange(s), indexing="ij"))  # fmt: skip
res, wall = walks(a.seconds, meta, genomes[g_idx], keys[s_idx], a.velocity, load_kg[g_idx, l_idx])
fell = np.asarray(res.fell).reshape(n, k, s)
walked = np.asarray(res.seconds_walked).reshape(n, k, s)
rows = [{"genome": names[i], "falls": int(fell[i].sum()),
         "fell_at_pct": sorted({a.loads[j] for j in range(k) if fell[i, j].any()}),
         "first_fall_s": float(walked[i][fell[i]].min()) if fell[i].any() else None}
        for i in range(n)]  # fmt: skip
print(f"{n} genomes × {k} loads × {s} keys × {a.seconds:g} s in {wall:.0f} s")
for r in sorted(rows, key=lambda r: r["falls"]):
    print(f"  {r['genome']}: {r['falls']}/{k * s} fell; loads {r['fell_at_pct']}")
report = {"command": "python results/probes/start_screen.py " + " ".join(sys.argv[1:]),
          "generation": gen, "seeds": a.seeds, "loads_pct": a.loads,
          "seconds": a.seconds, "velocity_m_s": a.velocity, "wall_s": wall,
          "never_fell": [r["genome"] for r in rows if r["falls"] == 0], "rows": rows}  # fmt: skip
Path(a.out).write_text(json.dumps(report, indent=1))
print(f"wrote {a.out}")
