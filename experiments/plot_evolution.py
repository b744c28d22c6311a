"""Fitness over generations of one or more runs (their metrics.jsonl), as one PNG.

    python experiments/plot_evolution.py results/cpu_run_a3 results/cpu_run --labels A3 A4 \\
        --out results/evolution_cpu.png

Each run folder is what `experiments/tango.py --out` wrote. Solid: best of the generation;
dashed: population mean; fitness is equation (2), higher is better.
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


def main(argv=None) -> int:
    p = Parser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", type=Path, help="run folders (tango.py --out)")
    p.add_argument("--labels", nargs="+", default=None, help="one legend label per run")
    p.add_argument("--out", type=Path, required=True, help="PNG to write")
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
    fig, ax = plt.subplots(figsize=(7, 4))
    for rows, label in zip(data, labels, strict=True):
        g = [r["generation"] for r in rows]
        (line,) = ax.plot(g, [r["best_fitness"] for r in rows], label=f"{label} best")
        ax.plot(g, [r["mean_fitness"] for r in rows], "--", color=line.get_color(),
                label=f"{label} mean")  # fmt: skip
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness, eq. (2) (higher is better)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
