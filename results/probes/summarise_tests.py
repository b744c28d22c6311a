"""Four lines per genome of #10's three tests, from the JSONs its probes are saved as (session 44;
sessions 42-44's tables in EVOLUTION.md were read off these files by hand):

    python results/probes/summarise_tests.py g23_gen125 blend_a73_a74_a0.5 a75_gen5
    python results/probes/summarise_tests.py --rates climb58_load_seed1_3trials  # session 46
    bash results/probes/run_tests.sh NAME  # writes the four JSONs this reads (session 47)

reads results/probes/<name>_velocity_7x10x20s.json (velocity.py --trials 10 --seconds 20),
<name>_noise_internal_0_10_50.json (noise.py --levels 0,10,50 --kinds internal) and
<name>_load.json (load.py). A load is carried when every walk at it went at least 98 % of
load.py's course without a fall; "up to" is the last load of the unbroken run from 0 %, with
its torque per metre over the unloaded one. With --rates it reads results/probes/<name>.json,
a load.py result with --trials K, and prints how many of the K walks carried each load.
jax-free: it only reads JSON.
"""

import json
import sys
from pathlib import Path

HERE = Path(__file__).parent
# each test's JSON is <name>_<suffix>.json; run_tests.sh writes them (tests/test_probes.py checks
# that its names are these)
SUFFIX = {"load": "load", "velocity": "velocity_7x10x20s", "noise": "noise_internal_0_10_50",
          "load3": "load_seed1_3trials"}  # fmt: skip


def velocity_cells(d: dict) -> list[str]:
    """'up/walks (mean |v| m/s)' per push target, in the sweep's order."""
    return [
        f"{c['desired_m_s']:+g}: {sum(not w['fell'] for w in c['walks'])}/{len(c['walks'])}"
        f" ({c['mean_abs_actual_m_s']:.3f})"
        for c in d["sweep"]
    ]


def walk_carried(walk: dict, course_m: float) -> bool:
    # load.py's covered_distance is "within 2 % of the course", which a walk that went on past
    # it at more than the push's speed is not; a carry is no fall and at least 98 % of it
    return not walk["fell"] and walk["distance_m"] >= 0.98 * course_m


def carried(row: dict, course_m: float) -> bool:
    """Every walk at this load carried it."""
    return all(walk_carried(w, course_m) for w in row["walks"])


def load_cells(d: dict) -> str:
    """The unbroken carry from 0 % with its torque ratio, and the other loads carried."""
    loads, t0 = d["loads"], d["loads"][0]["torque_over_distance_nms"]
    run = 0
    while run < len(loads) and carried(loads[run], d["distance_m"]):
        run += 1
    head = (
        f"up to {loads[run - 1]['load_pct']:.0f} % "
        f"({loads[run - 1]['torque_over_distance_nms'] / t0:.2f}x)"
        if run
        else "none from 0 %"
    )
    rest = [f"{r['load_pct']:.0f}" for r in loads[run:] if carried(r, d["distance_m"])]
    return head + (f"; also {', '.join(rest)} %" if rest else "")


def rate_cells(d: dict) -> str:
    """'load %: carried/walks' per load, then the totals, for load.py with --trials K."""
    rows = [(r["load_pct"], sum(walk_carried(w, d["distance_m"]) for w in r["walks"]),
             len(r["walks"])) for r in d["loads"]]  # fmt: skip
    cells = " ".join(f"{pct:.0f}:{k}/{n}" for pct, k, n in rows)
    return f"{cells}\n  carried {sum(k for _, k, _ in rows)} of {sum(n for _, _, n in rows)} walks"


def summary(name: str) -> str:
    """The genome's lines; a test whose JSON is missing (not run yet, or it failed) says so, and
    a name with none of the three JSONs is an error (a typo, most likely)."""
    paths = {t: HERE / f"{name}_{SUFFIX[t]}.json" for t in ("velocity", "noise", "load")}
    if not any(p.exists() for p in paths.values()):
        sys.exit(f"summarise_tests.py: NAME: no {name}_<test>.json in {HERE} "
                 f"(run_tests.sh {name} writes them)")  # fmt: skip
    d = {t: json.loads(p.read_text()) if p.exists() else None for t, p in paths.items()}
    lines = {t: f"not run (no {p.name})" for t, p in paths.items() if d[t] is None}
    if d["velocity"] is not None:
        lines["velocity"] = "  ".join(velocity_cells(d["velocity"]))
    if d["noise"] is not None:
        n = d["noise"]["summary"]["internal"]
        lines["noise"] = " / ".join(f"{n[k]:.1f}" for k in ("at_0_pct", "at_10_pct", "at_50_pct"))
    if d["load"] is not None:
        lines["load"] = load_cells(d["load"])
    return (
        f"{name}\n  velocity: {lines['velocity']}\n"
        f"  noise steps 0 / 10 / 50 %: {lines['noise']}\n  load.py 60 m: {lines['load']}"
    )


if __name__ == "__main__":
    rates = sys.argv[1:2] == ["--rates"]
    names = sys.argv[1 + rates :]
    if not names:
        sys.exit(
            "usage: summarise_tests.py [--rates] NAME [NAME ...] (file stems in results/probes)"
        )
    if rates:
        print("\n".join(f"{a}\n  {rate_cells(json.loads((HERE / f'{a}.json').read_text()))}"
                        for a in names))  # fmt: skip
    else:
        print("\n".join(summary(a) for a in names))
