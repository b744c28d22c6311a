"""Command-line plumbing: argument types that refuse bad input in one line naming the flag."""

from __future__ import annotations

import argparse
import math
import sys

from tangojax import limits


class Parser(argparse.ArgumentParser):
    """argparse that prints ONE line (no usage block) and exits 2 on bad input."""

    def error(self, message):  # noqa: D102
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def fail(prog: str, message: str, code: int = 2):
    sys.stderr.write(f"{prog}: error: {message}\n")
    raise SystemExit(code)


def _number(kind, test, what):
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if isinstance(v, float) and not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{text!r} is not finite")
        if not test(v):
            raise argparse.ArgumentTypeError(f"{text!r} must be {what}")
        return v

    return parse


positive_float = _number(float, lambda v: v > 0, "> 0")
nonneg_float = _number(float, lambda v: v >= 0, "≥ 0")
any_float = _number(float, lambda v: True, "a number")
positive_int = _number(int, lambda v: v > 0, "a whole number > 0")
nonneg_int = _number(int, lambda v: v >= 0, "a whole number ≥ 0")


def wiring_value(name: str):
    """argparse type of the controller.Wiring field `name`, within its `limits` range."""
    return _number(float, lambda v: limits.ok(name, v), f"in {limits.text(name)}")


def add_load_flag(p: argparse.ArgumentParser) -> None:
    """--load-pct P (alias --load): an extra torso load of P % of the body's own mass (§5.3),
    as `sim.load_kg`; parsed into `args.load_pct`."""
    p.add_argument("--load-pct", "--load", dest="load_pct", type=nonneg_float, default=0.0,
                   metavar="P", help="extra torso load, %% of the body's own mass (§5.3; "
                   "default 0)")  # fmt: skip


def add_walk_flags(p: argparse.ArgumentParser) -> None:
    """--knee-pressure / --knee-extend-rad-s / --push-off-deadzone / --ankle-torque-nm /
    --hip-torque-nm / --max-flight-s / --push-point / --push-max-n: override the walk settings
    that a genome file records (controller.Wiring, the hop limit, the push point and cap; tango.py
    writes them into champion.npz).
    `walk_flags(args)` collects them for `genome.walk_settings`."""
    p.add_argument(
        "--knee-pressure",
        choices=("always", "stance"),
        default=None,
        help="(h) foot pressure straightens every knee (always) or the stance knee "
        "only (default: as the genome file records, else always)",
    )
    p.add_argument("--knee-extend-rad-s", type=wiring_value("knee_extend_rad_s"), default=None,
                   help="top knee extension speed, rad/s per unit activation "
                   "(default: as the genome file records, else 10)")  # fmt: skip
    p.add_argument("--push-off-deadzone", type=wiring_value("push_off_deadzone"), default=None,
                   help="(j) ankle push-off reads the COM output beyond ± this "
                   "only (default: as the genome file records, else 0)")  # fmt: skip
    p.add_argument("--ankle-torque-nm", type=wiring_value("ankle_torque_nm"), default=None,
                   help="the ankle motor's top torque, N·m per unit activation (default: as "
                   "the genome file records, else 100)")  # fmt: skip
    p.add_argument("--hip-torque-nm", type=wiring_value("hip_torque_nm"), default=None,
                   help="the hip motor's top torque, N·m per unit activation of HT (default: as "
                   "the genome file records, else 100)")  # fmt: skip
    p.add_argument("--max-flight-s", type=positive_float, default=None,
                   help="a walk ends as a fall when both feet stay in the air longer than this "
                   "(s; default: as the genome file records, else no limit)")  # fmt: skip
    add_push_point_flag(p)
    p.add_argument("--push-max-n", type=push_max_value, default=None,
                   help=f"the push's saturation, {limits.PUSH_MAX_TEXT} (default: as the genome "
                   f"file records, else {limits.PUSH_MAX_DEFAULT_N:g})")  # fmt: skip


# argparse type of tango.py's --internal-noise / --external-noise: e as a fraction in
# limits.NOISE, checked as the flag is parsed (fitness.EvalConfig.validate checks it again)
noise_value = _number(float, lambda v: limits.within(v, *limits.NOISE),
                      f"a fraction in {limits.NOISE_TEXT}")  # fmt: skip


# argparse type of --push-max-n (walk.py & co., tango.py): a push cap in limits.PUSH_MAX_N (N),
# accepted by limits.push_max_n_ok, the one test limits.check_push_max_n makes too
push_max_value = _number(float, limits.push_max_n_ok, f"a number in {limits.PUSH_MAX_TEXT}")


def add_push_point_flag(p: argparse.ArgumentParser) -> None:
    """--push-point: where the push acts, overriding what a genome file records (load.py takes
    only this one of the walk flags)."""
    p.add_argument("--push-point", choices=limits.PUSH_POINTS, default=None,
                   help="where the push acts on the torso: its centre of mass or the hip (default: "
                   "as the genome file records, else com)")  # fmt: skip


def walk_flags(args) -> dict:
    """The `add_walk_flags` values of parsed `args` (None = as the genome file records)."""
    from tangojax.genome import WALK_KEYS  # late: genome loads MJX

    return {k: getattr(args, k) for k in WALK_KEYS}


def git_commit(path) -> str | None:
    """HEAD of the git checkout holding `path` (+ '+dirty' if tracked files changed), or None."""
    import subprocess

    def git(*a):
        return subprocess.run(["git", "-C", str(path), *a], capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()  # fmt: skip

    try:
        dirty = git("status", "--porcelain", "--untracked-files=no")
        return git("rev-parse", "HEAD") + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None
