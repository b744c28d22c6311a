"""Where on the torso the Fig. 6 load sits, and what that does to the torque ratio.

    python results/probes/load_placement.py results/champion.npz --as torso --out DIR
    python results/probes/load_placement.py results/champion.npz --as rod --out DIR

§5.3 says only that the torso's weight was raised by a share of the body's mass (32 kg of the
nominal 42 kg are waist + torso). tangojax puts the load as a point mass at the torso rod's
centre, T/2 above the hip (`tangojax.body._segment_props`). This probe walks experiments/load.py's
course with the load placed otherwise, by wrapping `_segment_props` for this process only:

  --as torso  the waist sphere and torso rod both scaled to carry it, in proportion to their
              masses: the torso's centre of mass stays where it is unloaded (0.3 T above the hip)
  --as rod    the torso rod scaled to carry it: the point's centre of mass (T/2), plus the rod's
              own inertia about it

and writes load.py's load.json and load.png (with "placement" added) into --out.
"""

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "experiments"))

import load as L  # noqa: E402

from tangojax import body  # noqa: E402

_POINT = body._segment_props


def _torso(p):
    unloaded_kg = p.waist_mass_kg + p.torso_mass_kg
    scale = (unloaded_kg + p.torso_load_kg) / unloaded_kg  # the torso rod follows the waist
    return _POINT(p.replace(waist_mass_kg=p.waist_mass_kg * scale,
                            torso_load_kg=p.torso_load_kg * 0.0))  # fmt: skip


def _rod(p):
    torso, *legs = _POINT(p)
    m, pos, (i_perp, _, i_axial) = torso
    ml = p.torso_load_kg
    # a point has no inertia of its own about its centre; a rod does
    spread = ml * p.torso_length_m**2 / 12.0
    axial = 0.5 * ml * body.TORSO_RADIUS_M**2
    return ((m, pos, (i_perp + spread, i_perp + spread, i_axial + axial)), *legs)


PLACEMENTS = {"torso": _torso, "rod": _rod}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="load_placement.py", description=__doc__.split("\n")[0])
    ap.add_argument("genome")
    ap.add_argument("--as", dest="placement", choices=sorted(PLACEMENTS), required=True)
    ap.add_argument("--out", required=True)
    args, rest = ap.parse_known_args(argv)
    body._segment_props = PLACEMENTS[args.placement]
    rc = L.main(["--genome", args.genome, "--out", args.out, *rest])
    out = Path(args.out) / "load.json"
    data = json.loads(out.read_text())
    data["placement"] = {"as": args.placement, "doc": __doc__.split("\n\n")[2].strip()}
    data["command"] = "python results/probes/load_placement.py " + " ".join(sys.argv[1:])
    out.write_text(json.dumps(data, indent=1))
    return rc


if __name__ == "__main__":
    sys.exit(main())
