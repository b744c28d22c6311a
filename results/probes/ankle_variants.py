"""G4 genomes with a larger ankle motor and the same small-signal ankle stiffness.

    python results/probes/ankle_variants.py   # writes g201_ankle150_gainAV.npz, ..._ankle200_...
    python results/probes/ankle_variants.py results/probes/g4_gen417.npz   # g417_ankle150_...

The ankle's torque is T·|σ(g·y_AV)| (controller.commands), so near rest it is a spring of
T·g·|w| N·m/rad. Each file raises the cap T from 100 to 150 or 200 N·m, lowers the AV neuron's
gain g by the same factor, and records T (eval_ankle_torque_nm), so walk.py, load.py and
`tango.py --init` walk it as wired (results/EVOLUTION.md, session 12; A34 starts from the 150).
"""

import json
import re
import sys

import numpy as np

from tangojax import body, controller, genome

SOURCES = sys.argv[1:] or ["results/probes/g4_gen201.npz"]


def save_wired(out: str, genes, meta: dict, sets: str, caps: dict) -> None:
    """`genes` with `sets` applied, saved with the motor caps (Wiring fields, N·m) recorded as
    tango.py records them, so every script walks the file so wired."""
    eval_cfg = json.loads(str(meta["eval_config_json"])) | caps
    wired = {f"eval_{k}": v for k, v in caps.items()} | {"eval_config_json": json.dumps(eval_cfg)}
    genome.save(out, genome.apply_set(genes, sets), **(meta | wired))


def write_variants(source: str) -> None:
    """Write <tag>_ankle{150,200}_gainAV.npz and <tag>_ankle150_hip150.npz next to the probes;
    tag g201 for g4_gen201.npz."""
    tag = "g" + re.search(r"gen(\d+)", source).group(1)
    genes, meta = genome.load(source)
    p = controller.from_genes(genes[body.NUM_GENES :])
    gain_av = float(np.asarray(p.gain)[controller.AV])
    for ankle_nm in (150.0, 200.0):
        scale = controller.T_SCALE_NM[2] / ankle_nm
        out = f"results/probes/{tag}_ankle{ankle_nm:.0f}_gainAV.npz"
        sets = f"gain[AV]={gain_av * scale:.5f}"
        save_wired(out, genes, meta, sets, {"ankle_torque_nm": ankle_nm})
        print(f"{out}: gain[AV] {gain_av:.4f} -> {gain_av * scale:.4f}, ankle cap {ankle_nm:g} N·m")
    # both caps at 150 N·m; the hip's small-signal torque kept through its input weight (e),
    # since gain[HT] is near its lower bound 0.2 (session 13)
    w_ht = float(np.asarray(p.w_hip_torque)[0])
    scale = 100.0 / 150.0
    out = f"results/probes/{tag}_ankle150_hip150.npz"
    sets = f"gain[AV]={gain_av * scale:.5f},w_hip_torque[0]={w_ht * scale:.5f}"
    save_wired(out, genes, meta, sets, {"ankle_torque_nm": 150.0, "hip_torque_nm": 150.0})
    print(f"{out}: gain[AV] x2/3, w_hip_torque {w_ht:.4f} -> {w_ht * scale:.4f}, caps 150 N·m")


for src in SOURCES:
    write_variants(src)
