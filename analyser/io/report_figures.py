"""The report's own figures (PNG bytes): 2-D sections as small multiples, and the region and
bijection graphs drawn with a networkx layout.

Small multiples replace one 3-D point cloud by several sections side by side: the pose
space at several values of its last axis (for the 3-RPR, the platform angle phi), the joint
space at several values of its first joint, each a lookup of a pixel grid in the tree
(`analyser.io.plot.section`).
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from .plot import ASPECT_COLOURS, _palette, q_section_image, section  # noqa: E402

__all__ = ["section_multiples", "region_graph_figure", "bijection_graph_figure", "png", "SECTIONS"]

SECTIONS = 6
EMPTY, BAND = "#ffffff", "#202020"


def png(fig, dpi: int = 96) -> bytes:
    """A figure as PNG bytes (and closed)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()


def _values(lo: float, hi: float, k: int) -> np.ndarray:
    """k section values spread over (lo, hi), off its ends (cell centres of k slabs)."""
    return lo + (np.arange(k) + 0.5) * (hi - lo) / k


def _row(axes_row, tree, values, cmap, free, fixed_axis, at_values, names, other_fixed):
    for ax, v in zip(axes_row, at_values):
        at = dict(other_fixed)
        if fixed_axis is not None:
            at[fixed_axis] = v
        img, extent = section(tree, values, free, at, resolution=180)
        ax.imshow(np.where(img < 0, cmap.N - 1, img), origin="lower", extent=extent, cmap=cmap,
                  vmin=-0.5, vmax=cmap.N - 0.5, interpolation="nearest", aspect="auto")
        ax.set_title(f"{names[fixed_axis]} = {v:.3g}" if fixed_axis is not None else "", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.set_xlabel(names[free[0]], fontsize=8)
    axes_row[0].set_ylabel(names[free[1]], fontsize=8)


def section_multiples(analysis, k: int = SECTIONS) -> list[tuple[str, bytes]]:
    """[(caption, PNG)]: W sections (aspects; uniqueness domains) at k values of the last pose
    axis, and Q sections (number of DKM solutions) at k values of the first joint."""
    robot, ws, js, d = analysis.robot, analysis.workspace, analysis.joint_space, analysis.domains
    pose = [s.name for s in robot.pose]
    joints = [s.name for s in robot.joints]
    n = robot.n
    out = []
    # W: fix the last pose axis (the others beyond two at their middle)
    fixed = n - 1 if n >= 3 else None
    free = tuple(a for a in range(n) if a != fixed)[:2]
    others = {a: float(ws.tree.lo[a] + ws.tree.hi[a]) / 2 for a in range(n) if a not in free and a != fixed}
    at_values = _values(ws.tree.lo[fixed], ws.tree.hi[fixed], k) if fixed is not None else [None]
    na = len(analysis.aspects.aspects)
    asp_cmap = ListedColormap([ASPECT_COLOURS[i % len(ASPECT_COLOURS)] for i in range(na)] + [BAND, EMPTY])
    lab = analysis.aspects.label
    asp_values = np.where(lab >= 0, lab, np.where(ws.in_w, na, na + 1))
    nu = len(d.uniqueness_domains)
    pal = list(_palette(max(nu, 1)))
    ud_cmap = ListedColormap(pal + [BAND, EMPTY])
    ud_values = np.where(d.uniqueness_domain >= 0, d.uniqueness_domain % len(pal),
                         np.where(ws.in_w, len(pal), len(pal) + 1))
    for title, values, cmap in ((f"W sections: the {na} aspects (black: singular and boundary leaves)", asp_values,
                                 asp_cmap),
                                (f"W sections: the {nu} uniqueness domains (black: S and S_c)", ud_values, ud_cmap)):
        fig, axes = plt.subplots(1, len(at_values), figsize=(2.15 * len(at_values) + 0.4, 2.5), squeeze=False,
                                 sharey=True, constrained_layout=True)
        _row(axes[0], ws.tree, values, cmap, free, fixed, at_values, pose, others)
        out.append((title, png(fig)))
    # Q: fix the first joint
    fixed = 0 if n >= 3 else None
    free = tuple(a for a in range(n) if a != fixed)[:2]
    others = {a: float(js.lo[a] + js.hi[a]) / 2 for a in range(n) if a not in free and a != fixed}
    at_values = _values(js.lo[fixed], js.hi[fixed], k) if fixed is not None else [None]
    top = int(max(js.counts.max(initial=0), 1))
    sol = plt.get_cmap("viridis", top + 1)
    cmap = ListedColormap([matplotlib.colors.to_hex(sol(i)) for i in range(top + 1)] + [BAND, EMPTY])
    values = np.where(js.counts >= 0, js.counts, top + 1)
    fig, axes = plt.subplots(1, len(at_values), figsize=(2.15 * len(at_values) + 0.4, 2.5), squeeze=False,
                             sharey=True, constrained_layout=True)
    for ax, v in zip(axes[0], at_values):
        at = dict(others)
        if fixed is not None:
            at[fixed] = v
        img, extent = q_section_image(js, values, free, at, band=top + 1, resolution=180)
        ax.imshow(img, origin="lower", extent=extent, cmap=cmap, vmin=-0.5, vmax=cmap.N - 0.5,
                  interpolation="nearest", aspect="auto")
        ax.set_title(f"{joints[fixed]} = {v:.3g}" if fixed is not None else "", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.set_xlabel(joints[free[0]], fontsize=8)
    axes[0][0].set_ylabel(joints[free[1]], fontsize=8)
    present = sorted({int(c) for c in np.unique(js.counts) if c >= 0})
    for c in present:
        axes[0][-1].plot([], [], "s", color=matplotlib.colors.to_hex(sol(c)), label=f"{c}")
    axes[0][-1].plot([], [], "s", color=BAND, label="g(S)")
    axes[0][-1].legend(fontsize=6, loc="upper right", title="solutions", title_fontsize=6)
    out.append(("Q sections: number of DKM solutions (black: the band around g(S))", png(fig)))
    return out


def region_graph_figure(analysis) -> bytes:
    """The basic regions (coloured by aspect, area by volume) and their adjacency across S_c."""
    G = analysis.domains.region_graph()
    fig, ax = plt.subplots(figsize=(7.5, 6), constrained_layout=True)
    if len(G):
        pos = nx.spring_layout(G, seed=0, k=1.6 / np.sqrt(max(len(G), 1)))
        vol = np.array([G.nodes[v]["volume"] for v in G])
        size = 60 + 900 * vol / max(vol.max(), 1e-12)
        colours = [ASPECT_COLOURS[G.nodes[v]["aspect"] % len(ASPECT_COLOURS)] for v in G]
        nx.draw_networkx_edges(G, pos, ax=ax, edge_color="#9098a8", width=0.8)
        nx.draw_networkx_nodes(G, pos, ax=ax, node_size=size, node_color=colours, edgecolors="#333", linewidths=0.5)
        nx.draw_networkx_labels(G, pos, {v: f"R{v}" for v in G}, ax=ax, font_size=6)
        for a in analysis.aspects.aspects:
            ax.plot([], [], "o", color=ASPECT_COLOURS[a.id % len(ASPECT_COLOURS)], label=f"WA{a.id + 1}")
        ax.legend(fontsize=7, loc="upper left", ncol=2)
    ax.set_title(f"Region graph: {G.number_of_nodes()} basic regions, {G.number_of_edges()} adjacencies across S_c",
                 fontsize=10)
    ax.axis("off")
    return png(fig)


def bijection_graph_figure(analysis) -> bytes:
    """Regions (left, by aspect) and joint-space domains (right): an edge from each region to the
    domain its image covers."""
    G = analysis.domains.bijection_graph()
    regions = sorted((v for v in G if G.nodes[v]["kind"] == "region"),
                     key=lambda v: (G.nodes[v]["aspect"], int(v[1:])))
    domains = sorted((v for v in G if G.nodes[v]["kind"] == "domain"), key=lambda v: int(v[1:]))
    height = max(4.0, 0.13 * len(regions))
    fig, ax = plt.subplots(figsize=(7.5, height), constrained_layout=True)
    pos = {v: (0.0, 1 - i / max(len(regions) - 1, 1)) for i, v in enumerate(regions)}
    pos.update({v: (1.0, 1 - (i + 0.5) / max(len(domains), 1)) for i, v in enumerate(domains)})
    if len(G):
        nx.draw_networkx_edges(G, pos, ax=ax, edge_color="#9098a8", width=0.6)
        nx.draw_networkx_nodes(G, pos, nodelist=regions, ax=ax, node_size=25,
                               node_color=[ASPECT_COLOURS[G.nodes[v]["aspect"] % len(ASPECT_COLOURS)]
                                           for v in regions])
        nx.draw_networkx_nodes(G, pos, nodelist=domains, ax=ax, node_size=220, node_color="#d9dfeb",
                               edgecolors="#333", linewidths=0.6, node_shape="s")
        nx.draw_networkx_labels(G, {v: (x + 0.04, y) for v, (x, y) in pos.items() if v in domains},
                                {v: f"{v}: {G.nodes[v]['solutions']} sol." for v in domains}, ax=ax,
                                font_size=8, horizontalalignment="left")
        if len(regions) <= 60:
            nx.draw_networkx_labels(G, {v: (x - 0.03, y) for v, (x, y) in pos.items() if v in regions},
                                    {v: v for v in regions}, ax=ax, font_size=5, horizontalalignment="right")
    ax.set_xlim(-0.2, 1.45)
    ax.set_title(f"Bijection graph: {len(regions)} basic regions -> {len(domains)} joint-space domains", fontsize=10)
    ax.axis("off")
    return png(fig)
