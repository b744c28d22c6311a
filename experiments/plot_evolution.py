"""Fitness over generations of one or more runs (their metrics.jsonl), as one PNG.

    python experiments/plot_evolution.py results/cpu_run_a3 results/cpu_run --labels A3 A4 \\
        --out results/evolution_cpu.png

Each run folder is what `experiments/tango.py --out` wrote. Solid: best of the generation;
dashed: population mean; fitness is equation (2), higher is better. With `--chain` the runs are
stages of one curriculum, each seeded from the one before (`tango.py --init`): they are drawn
one after another on the generation axis, with a dotted line where a stage starts.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

try:
    import tangojax  # noqa: F401
except ImportError:  # running from a checkout without `pip install -e .`
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tangojax.cli import Parser, fail  # noqa: E402

PROG = "plot_evolution.py"


def read_metrics(folder: Path) -> list[dict]:
    """The generation rows of folder/metrics.jsonl; ValueError naming the file if unreadable."""
    f = folder / "metrics.jsonl"
    if not f.is_file():
        raise ValueError(f"{str(f)!r} does not exist")
    rows = []
    for n, line in enumerate(f.read_text().splitlines(), 1):
        if line.strip():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError as e:
                raise ValueError(f"{f}:{n} is not JSON ({e.msg})") from None
    if not rows or "best_fitness" not in rows[0]:
        raise ValueError(f"{f} holds no generation rows")
    return rows


def chain_offsets(data: list[list[dict]]) -> list[int]:
    """Generation offset of each run when the runs follow one another (`--chain`)."""
    offsets, start = [], 0
    for rows in data:
        offsets.append(start - rows[0]["generation"])
        start += rows[-1]["generation"] - rows[0]["generation"] + 1
    return offsets


def main(argv=None) -> int:
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", type=Path, help="run folders (tango.py --out)")
    p.add_argument("--labels", nargs="+", default=None, help="one legend label per run")
    p.add_argument("--out", type=Path, required=True, help="PNG to write")
    p.add_argument(
        "--chain", action="store_true", help="the runs are curriculum stages: draw them end to end"
    )
    args = p.parse_args(argv)
    if args.labels is not None and len(args.labels) != len(args.runs):
        fail(PROG, f"argument --labels: {len(args.labels)} labels for {len(args.runs)} runs")
    if not args.out.parent.is_dir():
        fail(PROG, f"argument --out: folder {str(args.out.parent)!r} does not exist")
    try:
        data = [read_metrics(r) for r in args.runs]
    except ValueError as e:
        fail(PROG, f"argument runs: {e}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = args.labels or [r.name for r in args.runs]
    offsets = chain_offsets(data) if args.chain else [0] * len(data)
    colours = plt.get_cmap("tab10" if len(data) <= 10 else "tab20").colors
    many = len(data) > 5  # then only "best" rows in the legend, so that it fits the figure
    fig, ax = plt.subplots(figsize=(9, 4))
    for i, (rows, label, off) in enumerate(zip(data, labels, offsets, strict=True)):
        g = [r["generation"] + off for r in rows]
        c = colours[i % len(colours)]
        ax.plot(g, [r["best_fitness"] for r in rows], color=c, label=f"{label} best")
        mean_label = None if many else f"{label} mean"
        ax.plot(g, [r["mean_fitness"] for r in rows], "--", color=c, lw=0.8, label=mean_label)
        if any(r.get("selected") is not None for r in rows):  # a run with --select-trials
            sel = [float("nan") if r.get("selected") is None else r["selected"] for r in rows]
            ax.plot(g, sel, ":", color=c, lw=1.2, label=f"{label} fixed-trial score")
        if args.chain and i:
            ax.axvline(g[0], color="grey", ls=":", lw=0.8)
    ax.set_xlabel("generation (stages end to end)" if args.chain else "generation")
    ax.set_ylabel("fitness, eq. (2) (higher is better)")
    ax.grid(alpha=0.3)
    if many:
        ax.plot([], [], "--", color="grey", lw=0.8, label="dashed: population mean")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
