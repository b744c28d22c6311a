"""Session 25: plot pareto_screen.py reports, torque ratio at 200 % against the share of the
fast walks that fell, one marker per carrier, one colour per run.

    python results/probes/pareto_plot.py results/probes/pareto_screen_a49.json \
        results/probes/pareto_screen_a48_a50.json --champion 1.785 --out results/probes/pareto.png

--champion draws the champion's ratio on the same screen course (blend_screen.py's alpha 0).
"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("reports", nargs="+")
p.add_argument("--measure", choices=["ratio", "cap_ratio"], default="ratio")
p.add_argument("--champion", type=float, default=None)
p.add_argument("--out", default="results/probes/pareto.png")
a = p.parse_args()
fig, ax = plt.subplots(figsize=(6.4, 5.4))
rng = np.random.default_rng(0)  # jitter only, so equal fall counts do not hide each other
for path in a.reports:
    rep = json.loads(Path(path).read_text())
    n_walks = rep["trials"] * len(rep["speeds_m_s"])
    speeds = " ".join(f"{v:+g}" for v in rep["speeds_m_s"])
    for run, e in rep["runs"].items():
        x = np.array([r[a.measure] for r in e["rows"]])
        y = np.array([r["falls"] for r in e["rows"]], float) / n_walks
        ax.scatter(x, y + rng.uniform(-0.01, 0.01, y.shape), s=18, alpha=0.8,
                   label=f"{Path(run).name} gen {e['generation']}: {len(x)} carriers, "
                   f"{len(e['clean'])} never fell in {n_walks} ({speeds} m/s)")  # fmt: skip
if a.champion is not None:
    ax.axvline(a.champion, color="k", ls="--", lw=1, label=f"champion {a.champion:.3f}")
ax.axvline(1.51, color="r", ls=":", lw=1, label="paper 1.51")
ax.set_xlabel(f"torque {a.measure.replace('_', ' ')}, 200 % over 0 % (60 m at 0.25 m/s)")
ax.set_ylabel(f"share of the fast walks that fell ({rep['seconds']:g} s each)")
ax.set_title("200 % carriers: cheaper carrying vs. falling at fast pushes", fontsize=9)
ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14))
fig.tight_layout()
fig.savefig(a.out, dpi=120)
print(f"wrote {a.out}")
