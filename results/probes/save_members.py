"""Saves chosen members of a run's latest population as genome files, for load.py and
velocity.py (session 45: pop_load_screen.py saves only the genomes within 2 % of the course at
every load, and the faster unloaded walks of G24's population go 62-87 m in 240 s).

    python results/probes/save_members.py runs/g24 g24_pop160 0 58 90
    # writes results/probes/g24_pop160_0.npz, ... (indices as in pop_load_screen.json's rows)

Each file carries the run's champion.npz metadata and where it came from (`screened_from`).
"""

import sys
from pathlib import Path

from _run import latest_population, save_genome

HERE = Path(__file__).parent


def save_members(run: Path, prefix: str, picks, out_dir: Path = HERE) -> list[Path]:
    """Writes out_dir/{prefix}_{i}.npz for each population index i of `run`'s latest checkpoint."""
    gen, pop, _, meta = latest_population(run)
    if not picks or not all(0 <= i < len(pop) for i in picks):
        sys.exit(f"save_members.py: INDEX must be in [0, {len(pop)}), got {list(picks)}")
    outs = [out_dir / f"{prefix}_{i}.npz" for i in picks]
    for i, out in zip(picks, outs, strict=True):
        save_genome(out, pop[i], meta, screened_from=f"{run} generation {gen} #{i}")
    return outs


if __name__ == "__main__":
    if len(sys.argv) < 4:
        sys.exit("usage: save_members.py RUN_DIR PREFIX INDEX [INDEX ...]")
    for out in save_members(Path(sys.argv[1]), sys.argv[2], [int(i) for i in sys.argv[3:]]):
        print(f"wrote {out}")
