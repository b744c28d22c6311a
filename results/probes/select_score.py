"""Session 15 probe: genomes scored on a run's fixed selection trials, as `tango.py
--select-trials N` scores its candidates (`fitness.make_select_fn`, the run's evaluation
settings from its config.json), e.g. A35's start against its champion:

    python results/probes/select_score.py results/cpu_run_a35 results/champion.npz \
        results/cpu_run_a35/champion.npz
"""

import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from tangojax import fitness, genome

config = json.loads((Path(sys.argv[1]) / "config.json").read_text())
run = config["run"]
select_fn = fitness.make_select_fn(fitness.EvalConfig(**config["eval"]), run["select.trials"],
                                   run["select.seed"])  # fmt: skip
paths = sys.argv[2:]
genes = jnp.stack([jnp.asarray(genome.load(p)[0], jnp.float32) for p in paths])
_, scores = select_fn(jax.random.PRNGKey(0), genes[:1], genes)  # the training walks are unused
for p, s in zip(paths, np.asarray(scores), strict=True):
    print(f"{p}: {float(s):.4f} on {run['select.trials']} fixed trials (higher is better)")
