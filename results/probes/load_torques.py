"""Which motor a load saturates: hip, knee and ankle torque of genomes walking loaded at 0.25 m/s.

    python results/probes/load_torques.py > results/probes/load_torques.txt   # ~2 min on CPU

For each genome (G4 generations 201 and 265, the champions before and since session 12, and
generation 201 with the ankle's cap raised to 150 / 200 N·m and the AV neuron's gain lowered
by the same factor, so that the ankle's small-signal stiffness T·g·|w| is unchanged: the files
of results/probes/ankle_variants.py), walks of 10 s at 0.25 m/s with loads of 0–200 %
of its body mass, one key each, all in one vmapped call per wiring. Per joint (both legs
pooled, steps before the fall only): the 99th percentile of |τ| and the share of time within
5 % of the motor's top torque per unit activation (100 N·m; the ankle's as wired).
"""

import jax
import jax.numpy as jnp
import numpy as np

from tangojax import body, controller, genome, sim

LOADS_PCT = (0, 50, 100, 116, 130, 150, 200)
SECONDS = 10.0
VELOCITY_M_S = 0.25


def variant(path: str):
    """Genes and walk settings (the ankle cap included) as the genome file records them."""
    g, meta = genome.load(path)
    return g, genome.walk_settings(meta)


def probe(label, g, settings, base):
    cfg = sim.SimConfig(seconds=SECONDS, record_every=1, early_exit=False, **settings)
    genes = jnp.asarray(g, jnp.float32)
    mass = float(sim.body_mass_kg(genes))
    load_kg = sim.load_kg(genes, jnp.asarray(LOADS_PCT, jnp.float32))
    key = jax.random.PRNGKey(11)
    sc = jax.vmap(lambda kg: sim.scenario(genes, key, VELOCITY_M_S, load_kg=kg))(load_kg)
    res, tr = jax.jit(jax.vmap(lambda s: sim.rollout(base, s, cfg)))(sc)
    tau = np.abs(np.asarray(tr.torque_nm)).reshape(len(LOADS_PCT), -1, 2, 3)
    alive = np.asarray(tr.alive)
    caps = (controller.T_SCALE_NM[0], controller.T_SCALE_NM[1], settings["wiring"].ankle_torque_nm)
    print(f"{label} (body {mass:.1f} kg, ankle cap {caps[2]:g} N·m per unit activation)")
    print("  load %            " + " ".join(f"{p:6d}" for p in LOADS_PCT))
    print("  up s              " + " ".join(f"{float(t):6.2f}" for t in res.seconds_walked))
    for j, name in enumerate(("hip", "knee", "ankle")):
        p99, share = [], []
        for i in range(len(LOADS_PCT)):
            x = tau[i, alive[i], :, j].ravel()
            p99.append(np.percentile(x, 99) if x.size else np.nan)
            share.append(100 * np.mean(x >= 0.95 * caps[j]) if x.size else np.nan)
        print(f"  {name:5s} |τ| p99 N·m " + " ".join(f"{v:6.1f}" for v in p99))
        print(f"  {name:5s} at cap %    " + " ".join(f"{v:6.1f}" for v in share))


def main():
    base = body.base_model()
    for label, path in (
        ("G4 generation 201", "results/probes/g4_gen201.npz"),
        ("G4 generation 265", "results/probes/g4_gen265.npz"),
        ("gen 201, ankle cap 150, gain[AV] x 2/3", "results/probes/g201_ankle150_gainAV.npz"),
        ("gen 201, ankle cap 200, gain[AV] x 1/2", "results/probes/g201_ankle200_gainAV.npz"),
    ):
        probe(label, *variant(path), base)


if __name__ == "__main__":
    main()
