"""Session 19 probe: genomes on the straight line from a base genome (the champion) to targets
(carriers that lost a speed), g(α) = base + α·(target − base) (with --body-alphas, a second α
for the 10 body genes, crossed with --alphas for the controller genes), walked at the speeds the
target lost and over Fig. 6's course unloaded and at 200 %, to find a blend that keeps both.

    python results/probes/blend_screen.py --targets runs/cpu40/screen_5.npz runs/cpu40/screen_1.npz

Speeds: --trials walks of --seconds per speed, keys split(PRNGKey(--seed)) (default 5, apart from
velocity.py's seed 0, so the test stays unseen). Load course: one walk per load pushed to
0.25 m/s for 240 s, key split(PRNGKey(9))[0] (pop_load_screen.py's). Each part is one batched
call over every blend, with the base genome's wiring (its eval_* settings). Prints falls per
speed and the torque-per-metre ratio of 200 % over 0 %; saves blends that never fell and covered
60 m at both loads as TARGET_STEM_blend<α>.npz beside this file (--save) and writes the JSON.
"""

import argparse
import json
import sys
from pathlib import Path

import jax
import numpy as np
from _run import load_course, save_genome, screen_key, speed_grid

from tangojax import body, genome

p = argparse.ArgumentParser()
p.add_argument("--base", default="results/champion.npz")
p.add_argument("--targets", nargs="+", required=True)
p.add_argument("--alphas", type=float, nargs="+", default=[i / 10 for i in range(11)])
p.add_argument(
    "--body-alphas",
    type=float,
    nargs="+",
    default=None,
    help="α of the body genes, crossed with --alphas of the controller genes",
)
p.add_argument("--velocities", type=float, nargs="+", default=[-0.3, -0.25, 0.3])
p.add_argument("--trials", type=int, default=10)
p.add_argument("--seconds", type=float, default=20.0)
p.add_argument("--seed", type=int, default=5)
p.add_argument("--loads", type=float, nargs=2, default=[0.0, 200.0])
p.add_argument("--save", action="store_true")
p.add_argument("--out", default=str(Path(__file__).with_name("blend_screen.json")))
a = p.parse_args()

base, meta = genome.load(a.base)
blends, labels = [], []
for t in a.targets:
    g, m = genome.load(t)
    if genome.walk_settings(m) != genome.walk_settings(meta):
        sys.exit(f"blend_screen.py: error: --targets {t} has other walk settings than --base")
    for ab in a.body_alphas if a.body_alphas is not None else [None]:
        for al in a.alphas:
            w = np.full(len(base), al, np.float32)
            if ab is not None:
                w[: body.NUM_GENES] = ab
            blends.append(base + w * (g - base))
            labels.append((t, al, ab))
pop = np.asarray(blends, np.float32)  # (blends, genes)
n = len(pop)


# speeds: (blend, speed, trial)
nt = a.trials
keys = jax.random.split(jax.random.PRNGKey(a.seed), nt)
fell_v, _, wall_v = speed_grid(a.seconds, meta, pop, a.velocities, keys)

# load course: (blend, load)
course_m, speed = 60.0, 0.25  # Fig. 6: 60 m pushed to 0.25 m/s, as load.py walks
_, per_m, covered, _, wall_l = load_course(meta, pop, a.loads, screen_key(), course_m, speed)
ratio = per_m[:, 1] / per_m[:, 0]

print(f"{n} blends: speeds {a.velocities} × {nt} × {a.seconds:g} s in {wall_v:.0f} s; "
      f"loads {a.loads} × {course_m / speed:g} s in {wall_l:.0f} s")  # fmt: skip
rows = []
for i, (t, al, ab) in enumerate(labels):
    falls = fell_v[i].sum(axis=1).tolist()
    ok = covered[i].all() and not any(falls)
    rows.append(
        {
            "target": t,
            "alpha": al,
            "body_alpha": ab,
            "falls_per_speed": falls,
            "covered": covered[i].tolist(),
            "torque_per_m": per_m[i].tolist(),
            "ratio": float(ratio[i]),
            "passes": bool(ok),
        }
    )
    print(
        f"  {t} α={al:.2f}{'' if ab is None else f' body α={ab:.2f}'}: falls {falls} at "
        f"{a.velocities}, {course_m:g} m {covered[i].tolist()}, "
        f"torque/m {per_m[i, 0]:.1f} → {per_m[i, 1]:.1f}, ratio {ratio[i]:.3f}{'  ✓' if ok else ''}"
    )
    if ok and a.save:
        tag = f"{al:.2f}" if ab is None else f"{al:.2f}_body{ab:.2f}"
        f = Path(__file__).with_name(f"{Path(t).stem}_blend{tag}.npz")
        save_genome(
            f,
            pop[i],
            meta,  # its blended_from (the champion is a blend) gives way to this one's
            blended_from=f"{a.base} + {al:g}·({t} − {a.base})"
            + ("" if ab is None else f", the body genes at α = {ab:g}"),
        )
report = {
    "command": "python results/probes/blend_screen.py " + " ".join(sys.argv[1:]),
    "base": a.base,
    "velocities_m_s": a.velocities,
    "trials": nt,
    "seconds": a.seconds,
    "seed": a.seed,
    "loads_pct": a.loads,
    "wall_s": [wall_v, wall_l],
    "rows": rows,
}
Path(a.out).write_text(json.dumps(report, indent=1))
print(f"wrote {a.out}")
