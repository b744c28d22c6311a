"""Valid ranges of the controller's static wiring switches, in one place for the dataclass
validator (`controller.Wiring.validate`) and the command-line flags (`cli.add_walk_flags`,
`experiments/tango.py`). Free of jax, so that a bad flag fails before anything heavy loads."""

from __future__ import annotations

import math

# field -> (lo, hi, lo_open, hi_open)
WIRING_RANGES = {
    "knee_extend_rad_s": (0.0, 10.0, True, False),  # rad/s; 10 = V_SCALE_RAD_S of the knee
    "push_off_deadzone": (0.0, 1.0, False, True),  # of the COM output, a tanh in (−1, 1)
    "ankle_torque_nm": (0.0, 1000.0, True, False),  # N·m per unit activation
    "hip_torque_nm": (0.0, 1000.0, True, False),  # N·m per unit activation of HT
}


def text(name: str) -> str:
    """The range of `name` as an interval, e.g. '(0, 10]'."""
    lo, hi, lo_open, hi_open = WIRING_RANGES[name]
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def within(v: float, lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> bool:
    """Whether `v` is a finite number in the interval from `lo` to `hi` (either end open)."""
    if not math.isfinite(v):
        return False
    return (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)


def ok(name: str, v: float) -> bool:
    """Whether `v` is a finite number within the range of `name`."""
    return within(v, *WIRING_RANGES[name])
