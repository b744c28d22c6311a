"""G4 generation 201 with a larger ankle motor and the same small-signal ankle stiffness.

    python results/probes/ankle_variants.py   # writes g201_ankle150_gainAV.npz, ..._ankle200_...

The ankle's torque is T·|σ(g·y_AV)| (controller.commands), so near rest it is a spring of
T·g·|w| N·m/rad. Each file raises the cap T from 100 to 150 or 200 N·m, lowers the AV neuron's
gain g by the same factor, and records T (eval_ankle_torque_nm), so walk.py, load.py and
`tango.py --init` walk it as wired (results/EVOLUTION.md, session 12; A34 starts from the 150).
"""

import json

import numpy as np

from tangojax import body, controller, genome

SOURCE = "results/probes/g4_gen201.npz"

genes, meta = genome.load(SOURCE)
gain_av = float(np.asarray(controller.from_genes(genes[body.NUM_GENES :]).gain)[controller.AV])
for ankle_nm in (150.0, 200.0):
    scale = controller.T_SCALE_NM[2] / ankle_nm
    eval_cfg = json.loads(str(meta["eval_config_json"])) | {"ankle_torque_nm": ankle_nm}
    out = f"results/probes/g201_ankle{ankle_nm:.0f}_gainAV.npz"
    wired = {"eval_ankle_torque_nm": ankle_nm, "eval_config_json": json.dumps(eval_cfg)}
    genome.save(out, genome.apply_set(genes, f"gain[AV]={gain_av * scale:.5f}"), **(meta | wired))
    print(f"{out}: gain[AV] {gain_av:.4f} -> {gain_av * scale:.4f}, ankle cap {ankle_nm:g} N·m")
