"""Solver accuracy of cheaper MJX settings: the body issue's accuracy test, one row per setting.

A passive stand-and-fall of the nominal body (`body.base_model()`), `--seconds` long, stepped at
dt = 5 ms with each `--settings` ITERATIONS/LS_ITERATIONS pair, against the reference: dt / 4 with
the default 4 / 6 iterations. A setting passes when the pitch stays within 0.03 rad and the hip
height within 1 cm of the reference (the bounds of tests/test_body.py::test_timestep_accuracy).
Speed levers that fail here must not be used (BENCHMARKS.md).

    python experiments/accuracy.py --settings 4/6 2/4 1/4 --out runs/accuracy.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

try:
    import tangojax  # noqa: F401
except ImportError:  # running from a checkout without `pip install -e .`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tangojax.cli import Parser, fail, positive_float  # noqa: E402

PROG = "accuracy.py"
PITCH_BOUND_RAD, HIP_BOUND_M = 0.03, 0.01


def _setting(text: str) -> tuple[int, int]:
    try:
        it, ls = (int(v) for v in text.split("/"))
    except ValueError:
        raise ValueError(f"{text!r} is not ITERATIONS/LS_ITERATIONS, e.g. 4/6") from None
    if it < 1 or ls < 1:
        raise ValueError(f"{text!r}: both counts must be ≥ 1")
    return it, ls


def accuracy_rows(settings, seconds: float = 1.2) -> list[dict]:
    """One dict per (iterations, ls_iterations): max pitch / hip-height error of the passive
    stand-and-fall against dt / 4 at 4 / 6 iterations, and whether it is within the bounds.
    `tests/test_body.py::test_timestep_accuracy` runs this for the default setting."""
    import jax
    import numpy as np
    from mujoco import mjx

    from tangojax import body

    def passive(m, n, sub):
        def f(d, _):
            for _ in range(sub):
                d = mjx.step(m, d)
            return d, d.qpos

        return jax.lax.scan(f, mjx.make_data(m), None, length=n)[1]

    run = jax.jit(passive, static_argnums=(1, 2))
    m0 = body.base_model()
    n = round(seconds / body.TIMESTEP_S)
    fine = m0.replace(opt=m0.opt.replace(timestep=body.TIMESTEP_S / 4))
    ref = np.asarray(run(fine, n, 4))
    rows = []
    for it, ls in settings:
        m = m0.replace(opt=m0.opt.replace(iterations=it, ls_iterations=ls))
        q = np.asarray(run(m, n, 1))
        err = np.abs(q - ref)  # qpos: x, z (hip height), pitch, joints
        pitch, hip = float(err[:, 2].max()), float(err[:, 1].max())
        rows.append({"iterations": it, "ls_iterations": ls, "max_pitch_err_rad": pitch,
                     "max_hip_err_m": hip, "max_pitch_rad": float(np.abs(q[:, 2]).max()),
                     "passes": pitch < PITCH_BOUND_RAD and hip < HIP_BOUND_M})  # fmt: skip
    return rows


def main(argv=None) -> int:
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--settings", nargs="+", default=["4/6", "2/4", "2/2", "1/4"],
                   help="ITERATIONS/LS_ITERATIONS pairs (default 4/6 2/4 2/2 1/4)")  # fmt: skip
    p.add_argument("--seconds", type=positive_float, default=1.2, help="simulated s (default 1.2)")
    p.add_argument("--out", type=Path, default=None, help="write the rows as JSON here")
    args = p.parse_args(argv)
    try:
        settings = [_setting(s) for s in args.settings]
    except ValueError as e:
        fail(PROG, f"argument --settings: {e}")
    if args.out is not None and not args.out.parent.exists():
        fail(PROG, f"argument --out: folder {str(args.out.parent)!r} does not exist")

    rows = accuracy_rows(settings, args.seconds)
    for r in rows:
        print(f"iterations {r['iterations']} / ls {r['ls_iterations']}: pitch err "
              f"{r['max_pitch_err_rad']:.4f} rad, hip err {r['max_hip_err_m'] * 1e3:.1f} mm"
              f" -> {'passes' if r['passes'] else 'FAILS'}", flush=True)  # fmt: skip
    if args.out is not None:
        args.out.write_text(json.dumps({"seconds": args.seconds, "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
