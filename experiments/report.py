"""Write REPORT.md: every figure in --out, and the paper's headline numbers beside ours.

    python experiments/report.py                  # reads results/*.json, writes results/REPORT.md
    python experiments/report.py --out /tmp/res

Reads the JSON files that velocity.py, gait.py, noise.py and load.py wrote into the same folder;
a script that has not been run is listed as such. Every number carries the command behind it.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

try:
    import tangojax  # noqa: F401
except ImportError:  # running from a checkout without `pip install -e .`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tangojax.cli import Parser, fail  # noqa: E402

PROG = "report.py"
SCRIPTS = ("gait", "velocity", "noise", "load")
TARGET_SPEEDS_M_S = (0.1, 0.2, 0.3)  # #10's pushes, both ways
CAPTIONS = {
    "gait.png": "Fig. 3 — gait walking forward (top) and backward (bottom)",
    "gait.gif": "Fig. 3 — animation of both walks",
    "velocity.png": "Fig. 4 — desired vs actual velocity (left), foot-contact timing (right)",
    "noise.png": "Fig. 5 — mean forward steps (capped) against internal / external noise",
    "load.png": "Fig. 6 — carrying extra torso load: torque and work over the distance",
}


def parse(argv):
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--out",
        default="results",
        help="folder holding the scripts' JSON + figures; REPORT.md goes here",
    )
    return p.parse_args(argv)  # fmt: skip


def num(v, fmt="{:.3g}", unit="") -> str:
    return "n/a" if v is None else fmt.format(v) + unit


def settings(d: dict) -> str:
    return f"genome `{d['genome']}`, {d['trials']} trial(s), {d['seconds']:g} s walks"


def gait_rows(d: dict) -> list[tuple]:
    rows = []
    for name in ("forward", "backward"):
        shown = d["shown"][name]
        w = d["walks"][name][shown["trial"]]
        ours = (f"up {w['seconds_walked']:.2f} s, {w['distance_m']:+.2f} m, "
                f"{w['steps_forward']} fwd / {w['steps_backward']} bwd steps"
                + (" (fell)" if w["fell"] else ""))  # fmt: skip
        rows.append((f"Fig. 3 {name} walk", "walks (after 800 generations)", ours))
    return rows


def velocity_rows(d: dict) -> list[tuple]:
    pts = ", ".join(
        f"{c['desired_m_s']:+g}→{c['mean_abs_actual_m_s']:.2f}"
        for c in d["sweep"]
        if _at(c["desired_m_s"], TARGET_SPEEDS_M_S)
    )
    s = d["summary"]
    rows = [
        (
            "Fig. 4 left: \\|v\\| vs desired v",
            "a valley: \\|v\\| grows with the push both ways, ≈ 0 near 0",
            f"RMS \\|\\|v\\|−\\|v_d\\|\\| {s['rms_abs_velocity_error_m_s']:.3f} m/s; "
            f"{pts or 'no ±0.1–0.3 points'}; {fall_note(d['sweep'])}; "
            f"mean push {sum(c['mean_push_force_n'] for c in d['sweep']) / len(d['sweep']):.0f} N",
        )
    ]
    timing = "; ".join(
        f"{t['desired_m_s']:g} m/s: duty L {t['feet']['left']['duty_factor']:.2f} "
        f"R {t['feet']['right']['duty_factor']:.2f}"
        for t in d["timing"]
    )
    rows.append(("Fig. 4 right: foot timing", "contact timing changes with speed", timing))
    return rows


def _at(v: float, speeds) -> bool:
    return any(abs(abs(v) - s) < 1e-6 for s in speeds)


def fall_note(sweep: list[dict]) -> str:
    """Where the walks fell: the sweep's share overall says little, since it spans speeds
    outside #10's targets (0 and ±0.1–0.3 m/s), so those are counted apart."""
    falls = [(c["desired_m_s"], sum(w["fell"] for w in c["walks"]), len(c["walks"])) for c in sweep]
    target = [(n, k) for v, n, k in falls if _at(v, (0.0,) + TARGET_SPEEDS_M_S)]
    where = ", ".join(f"{v:+g} ({n}/{k})" for v, n, k in falls if n)
    fell_pct = 100 * sum(n for _, n, _ in falls) / sum(k for _, _, k in falls)
    return (
        f"fell {fell_pct:.0f} % of the walks over {falls[0][0]:+g}…{falls[-1][0]:+g}"
        f" m/s, {sum(n for n, _ in target)} of {sum(k for _, k in target)} at 0 and ±0.1–0.3"
        + (f"; falls at {where}" if where else "")
    )


def noise_rows(d: dict) -> list[tuple]:
    rows = []
    for pct, key, paper in ((10, "at_10_pct", 93), (50, "at_50_pct", 10)):
        ours = ", ".join(f"{k} {num(v[key], '{:.1f}')}" for k, v in d["summary"].items())
        rows.append((f"Fig. 5 mean forward steps at {pct} % noise (cap {d['cap']})",
                     f"{paper}", ours))  # fmt: skip
    return rows


def torque_cell(d: dict, row: dict) -> str:
    """Torque over the distance, how it was obtained, and the totals as walked."""
    walked = (
        f"walked {row['mean_distance_m']:.2f} m in {row['mean_seconds_walked']:.2f} s, "
        f"as walked {row['mean_torque_integral_nms']:.4g} N·m·s"
    )
    if row["torque_over_distance_nms"] is None:
        return f"n/a ({walked}; < {d['min_distance_m']:g} m walked)"
    how = "normalised per metre walked; " if row["any_normalised"] else ""
    return f"{row['torque_over_distance_nms']:.4g} N·m·s ({how}{walked})"


def load_rows(d: dict) -> list[tuple]:
    s, first, last = d["summary"], d["loads"][0], d["loads"][-1]
    return [
        ("§5.3 body mass / torso mass", "42 kg / 32 kg",
         f"{d['body_mass_kg']:.1f} kg / {d['torso_mass_kg']:.1f} kg"),
        (f"§5.3 total torque over {d['distance_m']:g} m, 0 % load", "193 kg·m (60 m)",
         torque_cell(d, first)),
        (f"§5.3 total torque, {last['load_pct']:g} % load", "292 kg·m (200 %)",
         torque_cell(d, last)),
        (f"§5.3 torque ratio {last['load_pct']:g} % vs 0 %", "1.51 (+51 %)",
         f"{num(s['torque_ratio_max_vs_0'])} (work: {num(s['work_ratio_max_vs_0'])}"
         + ("" if s.get("torque_cap_ratio_max_vs_0") is None
            else f"; motors' cap: {num(s['torque_cap_ratio_max_vs_0'])}") + ")"
         + fell_note(d, (first, last))),
        *joint_rows(s, first, last),
    ]  # fmt: skip


def joint_rows(s: dict, first: dict, last: dict) -> list[tuple]:
    """Which joints pay for the load: one row, if load.py recorded the split (since session 14)."""
    r = s.get("torque_by_joint_ratio_max_vs_0")
    a, b = first.get("torque_by_joint_over_distance_nms"), last.get(
        "torque_by_joint_over_distance_nms")  # fmt: skip
    if not (r and a and b):
        return []
    cell = "; ".join(f"{j} {a[j]:.0f} → {b[j]:.0f} N·m·s ({num(r[j])}×)" for j in a)
    return [(f"torque by joint (both legs), 0 → {last['load_pct']:g} %", "—", cell)]


def fell_note(d: dict, rows) -> str:
    """A warning when the walks behind a ratio fell short of the distance (per-metre estimate).
    A walk that stayed up but ended a little short of it (its speed under the target) is not
    normalised by load.py, so it is not a fall."""
    short = [r for r in rows if r.get("any_normalised", r["mean_distance_m"] < d["distance_m"])]
    if not short:
        return ""
    got = ", ".join(f"{r['mean_distance_m']:.2f} m at {r['load_pct']:g} %" for r in short)
    return f"; **fell before {d['distance_m']:g} m** ({got}): per-metre estimate, not a result"


ROWS = {"gait": gait_rows, "velocity": velocity_rows, "noise": noise_rows, "load": load_rows}


def report(folder: Path, data: dict) -> str:
    lines = ["# tangojax — §5 results beside the paper", "",
             f"Generated {time.strftime('%Y-%m-%d %H:%M')} by `python experiments/report.py "
             f"--out {folder}` from the JSON files in this folder.", "", "## Headline numbers", "",
             "| what | paper | ours | settings | command |", "|---|---|---|---|---|"]  # fmt: skip
    for name in SCRIPTS:
        if name not in data:
            lines.append(f"| {name}.py | | not run | | `python experiments/{name}.py …` |")
            continue
        d = data[name]
        for what, paper, ours in ROWS[name](d):
            lines.append(f"| {what} | {paper} | {ours} | {settings(d)} | `{d['command']}` |")
    lines += [
        "",
        'The paper\'s torque unit ("kg-m") is not defined; compare ratios, not '
        "absolute values. Ours: ∫Σ|τ|dt over the six joints (N·m·s). Nor does it say whether "
        "its torque is what the motors applied or the maximum torque the network gave them "
        "(Fig. 2's second actuator input, an ODE motor's force cap); the motors' cap is "
        "∫Σ cap dt over the same walks.",
        "",
        "## Figures",
        "",
    ]
    shown = set()
    for name in SCRIPTS:
        for fig in data.get(name, {}).get("figures", []) + (["gait.gif"] if name == "gait" else []):
            if (folder / fig).is_file() and fig not in shown:
                shown.add(fig)
                lines += [f"### {CAPTIONS.get(fig, fig)}", "", f"![{fig}]({fig})", "",
                          f"`{data[name]['command']}`", ""]  # fmt: skip
    for fig in sorted(p.name for p in folder.glob("*.png")):
        if fig not in shown:
            lines += [f"### {fig}", "", f"![{fig}]({fig})", ""]
    return "\n".join(lines) + "\n"


def main(argv=None):
    args = parse(sys.argv[1:] if argv is None else argv)
    folder = Path(args.out)
    if not folder.is_dir():
        fail(PROG, f"argument --out: {args.out} is not a folder (run the experiment scripts first)")
    data = {}
    for name in SCRIPTS:
        f = folder / f"{name}.json"
        if f.is_file():
            try:
                data[name] = json.loads(f.read_text())
            except json.JSONDecodeError as exc:
                fail(PROG, f"argument --out: {f} is not valid JSON ({exc.msg})")
    if not data:
        fail(PROG, f"argument --out: no {', '.join(s + '.json' for s in SCRIPTS)} in {args.out}")
    (folder / "REPORT.md").write_text(report(folder, data))
    print(f"wrote {folder / 'REPORT.md'} ({', '.join(sorted(data))})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
