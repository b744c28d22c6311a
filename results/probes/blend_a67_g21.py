"""Session 41 probe: blends α · A67's generation 58 + (1 − α) · G21's generation 264 (G21 descends
from A67, so the two share a lineage), saved beside this file with G21's metadata.

    python results/probes/blend_a67_g21.py 0.25 0.5 0.75   # writes blend_a67_g21_a0.25.npz, ...
"""

import sys
from pathlib import Path

from _run import save_genome

from tangojax import genome

HERE = Path(__file__).parent
a, _ = genome.load(str(HERE / "a67_gen58.npz"))
b, meta = genome.load(str(HERE / "g21_gen264.npz"))
for alpha in map(float, sys.argv[1:]):
    out = HERE / f"blend_a67_g21_a{alpha:g}.npz"
    save_genome(out, alpha * a + (1 - alpha) * b, meta, blend_alpha=alpha,
                blend_of="a67_gen58.npz, g21_gen264.npz")  # fmt: skip
    print(f"wrote {out}")
