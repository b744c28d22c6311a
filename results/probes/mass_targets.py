"""Session 32 probe: the champion with its body's mass genes moved toward the paper's mass
distribution (§5.3: 42 kg, 32 kg of it torso; the champion has 39.5 kg, 20 kg of it waist +
torso, its waist gene at the range's lower bound). Writes three targets for blend_screen.py,
which walks the straight line from the champion to each (only body genes differ):

    python results/probes/mass_targets.py
    python results/probes/blend_screen.py --targets results/probes/mass_waist16.npz \
        results/probes/mass_thigh1.5.npz results/probes/mass_paper.npz \
        --alphas 0 0.25 0.5 0.75 1.0 --velocities -0.3 -0.1 0.1 0.3 --trials 5 \
        --out results/probes/mass_screen.json
"""

from pathlib import Path

import numpy as np
from _run import save_genome

from tangojax import body, genome

here = Path(__file__).parent
base, meta = genome.load("results/champion.npz")
nominal = np.asarray(body.nominal_genes())
targets = {
    "mass_waist16": {0: 1.0},  # waist 8 -> 16 kg, so waist + torso 20 -> 40 kg
    "mass_thigh1.5": {1: 0.0},  # thigh 4.2 -> 1.5 kg; shank and foot are fractions of it
    "mass_paper": {i: nominal[i] for i in range(4)},  # the nominal masses: 42 kg, 32 kg torso
}
for name, genes in targets.items():
    g = base.copy()
    for i, v in genes.items():
        g[i] = v
    p = body.from_genes(g[: body.NUM_GENES])
    total, torso = float(p.total_mass_kg()), float(p.waist_mass_kg + p.torso_mass_kg)
    made_from = f"results/champion.npz with mass genes {sorted(genes)} set ({name})"
    save_genome(here / f"{name}.npz", g, meta, made_from=made_from)
    print(f"{name}: body {total:.1f} kg, waist + torso {torso:.1f} kg")
