"""Blends α · A + (1 − α) · B gene by gene and saves each blend beside this file with B's
metadata (session 42; session 41's blend_a67_g21.py is this with A67 and G21). A and B should
share a lineage, or the blend walks like neither.

    python results/probes/blend_pair.py a70_gen25.npz g22_gen289.npz a70_g22 0.25 0.5 0.75
    # writes blend_a70_g22_a0.25.npz, ... (A and B are file names in results/probes)
"""

import sys
from pathlib import Path

from _run import save_genome

from tangojax import genome

HERE = Path(__file__).parent


def blend(name_a: str, name_b: str, tag: str, alphas) -> None:
    """Writes blend_{tag}_a{α}.npz for each α."""
    a, _ = genome.load(str(HERE / name_a))
    b, meta = genome.load(str(HERE / name_b))
    for alpha in alphas:
        out = HERE / f"blend_{tag}_a{alpha:g}.npz"
        save_genome(out, alpha * a + (1 - alpha) * b, meta, blend_alpha=alpha,
                    blend_of=f"{name_a}, {name_b}")  # fmt: skip
        print(f"wrote {out}")


if __name__ == "__main__":
    if len(sys.argv) < 5:
        sys.exit("usage: blend_pair.py A.npz B.npz TAG ALPHA [ALPHA ...]")
    blend(sys.argv[1], sys.argv[2], sys.argv[3], map(float, sys.argv[4:]))
