"""The latest population of an experiments/tango.py run folder, shared by the probes."""

import json
from pathlib import Path

import numpy as np

from tangojax import checkpoint, evolve, ga, genome, sim


def latest_population(run: Path):
    """(generation, genomes (islands · pop, genes), GAConfig, champion.npz metadata) of `run`."""
    ga_cfg = ga.GAConfig(**json.loads((run / "config.json").read_text())["ga"])
    state = checkpoint.restore_latest(run / evolve.CHECKPOINT_DIR, ga_cfg)
    _, meta = genome.load(str(run / evolve.CHAMPION_FILE))
    pop = np.asarray(state.genomes).reshape(-1, sim.NUM_GENES)
    return int(state.generation), pop, ga_cfg, meta
