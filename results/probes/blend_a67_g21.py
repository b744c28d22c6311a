"""Session 41 probe: blends α · A67's generation 58 + (1 − α) · G21's generation 264 (G21 descends
from A67, so the two share a lineage), saved beside this file with G21's metadata.

    python results/probes/blend_a67_g21.py 0.25 0.5 0.75   # writes blend_a67_g21_a0.25.npz, ...
"""

import sys

from blend_pair import blend

blend("a67_gen58.npz", "g21_gen264.npz", "a67_g21", map(float, sys.argv[1:]))
