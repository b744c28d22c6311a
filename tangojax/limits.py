"""Valid ranges of the controller's static wiring switches, the push points, the direction
scores and x's pitch references, in one place for the dataclass validators
(`controller.Wiring.validate`, `fitness.EvalConfig.validate`) and the command-line flags
(`cli.add_walk_flags`, `experiments/tango.py`). Free of jax, so that a bad flag fails before
anything heavy loads."""

from __future__ import annotations

import math

# field -> (lo, hi, lo_open, hi_open)
WIRING_RANGES = {
    "knee_extend_rad_s": (0.0, 10.0, True, False),  # rad/s; 10 = V_SCALE_RAD_S of the knee
    "push_off_deadzone": (0.0, 1.0, False, True),  # of the COM output, a tanh in (−1, 1)
    "ankle_torque_nm": (0.0, 1000.0, True, False),  # N·m per unit activation
    "hip_torque_nm": (0.0, 1000.0, True, False),  # N·m per unit activation of HT
}

# where the push acts on the torso body (sim.push_xfrc): its centre of mass or the hip
PUSH_POINTS = ("com", "hip")


def check_push_point(point: str) -> None:
    """ValueError unless `point` is one of PUSH_POINTS."""
    if point not in PUSH_POINTS:
        raise ValueError(f"push_point must be one of {PUSH_POINTS}, got {point!r}")


# the push's saturation (sim.SimConfig.push_max_n), N: (lo, hi], finite. 250 N held a brace that
# leaned into the push (EVOLUTION.md, session 38); 10 kN is 25 body weights, past any walk's need
PUSH_MAX_N = (0.0, 10000.0)
PUSH_MAX_DEFAULT_N = 250.0  # sim.SimConfig.push_max_n, here so that the jax-free flags can say it
# the cap every run and genome file from before --push-max-n (session 39) was pushed with: what a
# file without the setting walks with, whatever the default becomes
PUSH_MAX_LEGACY_N = 250.0
PUSH_MAX_TEXT = f"({PUSH_MAX_N[0]:g}, {PUSH_MAX_N[1]:g}] N"  # as flags and errors write it


def push_max_n_ok(v: float) -> bool:
    """Whether `v` is a finite push cap in PUSH_MAX_N's (lo, hi] (N)."""
    return within(v, *PUSH_MAX_N, lo_open=True)


def check_push_max_n(v: float) -> None:
    """ValueError unless push_max_n_ok(v)."""
    if not push_max_n_ok(v):
        raise ValueError(f"push_max_n must be in {PUSH_MAX_TEXT}, got {v}")


# e of equations (3) and (4) during evolution (fitness.EvalConfig.internal_noise/external_noise),
# as a fraction: [lo, hi]. Fig. 5 tests up to 50 %; at 100 % a body parameter may reach 0
NOISE = (0.0, 0.5)
NOISE_TEXT = f"[{NOISE[0]:g}, {NOISE[1]:g}]"  # as flags and errors write it


def check_noise(name: str, v: float) -> None:
    """ValueError unless `v` is a finite noise level in NOISE's [lo, hi] (a fraction)."""
    if not within(v, *NOISE):
        raise ValueError(f"{name} must be a fraction in {NOISE_TEXT}, got {v}")


# how a trial's forward and backward walks combine (fitness.EvalConfig.direction_score and the
# heavy and fast trials' own rules): the worse of the two (the paper), their mean, or one only
DIRECTION_SCORES = ("worse", "mean", "forward", "backward")


# what x of equation (2) measures the torso's pitch from (fitness.EvalConfig.pitch_reference):
# upright (the paper) or the lean that cancels the push's moment about the hip (sim.push_lean_rad)
PITCH_REFERENCES = ("upright", "push")


def check_pitch_reference(reference: str) -> None:
    """ValueError unless `reference` is one of PITCH_REFERENCES."""
    if reference not in PITCH_REFERENCES:
        raise ValueError(f"pitch_reference must be one of {PITCH_REFERENCES}, got {reference!r}")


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
