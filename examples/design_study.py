"""A design study: how the 3-RPR's workspace, aspects, joint-space domains and uniqueness domains
change with the platform side B1B2 (the paper's 17.04).

    python examples/design_study.py [--depth 6] [--count 7] [--out out/design-study]

The same as ``analyser sweep rpr3 --param b1b2=15.5:18.5:7 --preset fast --out out/design-study``:
each design is analysed in its own process on a local pool over the cores (pass
``scheduler="tcp://host:8786"`` to `sweep` to use a Dask cluster); a second run reads the
designs already done. It writes out/design-study/report.html (the table, a figure per
quantity, a page per design) and, here, one overview figure, design_study.png.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from analyser import Options  # noqa: E402
from analyser.study import count_columns, sweep  # noqa: E402


def overview(table, path: Path) -> None:
    """Four panels against B1B2: W's volume, the aspects and uniqueness domains, the basic
    regions, and the joint-space domains by their number of DKM solutions."""
    rows = [r for r in table.rows if r["status"] == "done"]
    x = [r["b1b2"] for r in rows]
    fig, axes = plt.subplots(2, 2, figsize=(9, 6.2), sharex=True, constrained_layout=True)
    axes[0, 0].plot(x, [r["W_volume"] for r in rows], "o-")
    axes[0, 0].set_title("volume of the workspace W")
    for key, label in (("aspects", "aspects"), ("uniqueness_domains", "uniqueness domains")):
        axes[0, 1].plot(x, [r[key] for r in rows], "o-", label=label)
    axes[0, 1].set_title("aspects and uniqueness domains")
    axes[0, 1].legend()
    axes[1, 0].plot(x, [r["basic_regions"] for r in rows], "o-", color="C2")
    axes[1, 0].set_title("basic regions")
    for k, column in count_columns(table.columns, "domains"):
        axes[1, 1].plot(x, [table.value(r, column) for r in rows], "o-", label=f"{k} solutions")
    axes[1, 1].set_title("joint-space domains by DKM count")
    axes[1, 1].legend()
    for ax in axes[1]:
        ax.set_xlabel("B1B2 (the paper: 17.04)")
    for ax in (axes[0, 1], axes[1, 0], axes[1, 1]):
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    for ax in axes.flat:
        ax.axvline(17.04, color="#999", lw=0.8, ls="--")
        ax.grid(alpha=0.3)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--depth", type=int, default=6)
    ap.add_argument("--count", type=int, default=7)
    ap.add_argument("--out", default="out/design-study")
    args = ap.parse_args()
    table = sweep("rpr3", [f"b1b2=15.5:18.5:{args.count}"], args.out, Options(depth=args.depth), progress=True)
    print(table)
    for r in table.rows:
        print(f"B1B2 = {r['b1b2']:6.3f}: {r['status']:6}  aspects {r.get('aspects', '-')}, basic regions "
              f"{r.get('basic_regions', '-')}, uniqueness domains {r.get('uniqueness_domains', '-')}")
    overview(table, Path(args.out) / "design_study.png")
    print(f"report: {Path(args.out) / 'report.html'}; figure: {Path(args.out) / 'design_study.png'}")


if __name__ == "__main__":
    main()
