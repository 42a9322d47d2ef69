"""Figures of an analysis (PNG, matplotlib), as the paper's Figures 2, 3, 5 and 6, and 2-D sections.

Trees are drawn as scatters of leaf centres coloured by class (a voxel plot of 10^5 cells
takes 46 s, a scatter 0.7 s: DESIGN.md section 3). Sections are chosen by the robot's own
symbols, ``at={phi: 0.2}``, and drawn by locating a grid of pixels in the tree.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from .forked import fork_drawing  # noqa: E402
from .sections import check_sections, joint_section, pose_section  # noqa: E402
from ..model.errors import counted  # noqa: E402
from ..numerics.kinematics import wrap_pose  # noqa: E402
from ..sets.graph import lookup  # noqa: E402
from ..sets.workspace import CLASS_NAMES, INSIDE_NEG, INSIDE_POS, LIMIT, SINGULAR  # noqa: E402

__all__ = ["figures", "domain_figures", "path_figure", "cusp_figure", "scatter", "scatter_points", "section",
           "q_section_image", "q_points"]

MAX_POINTS = 30_000
PNG = {"compress_level": 1}   # fast to write; the figures are a few hundred kB
CLASS_COLOURS = ["#ffffff", "#3b75af", "#ef8636", "#202020", "#9ecae1"]
ASPECT_COLOURS = ["#3b75af", "#ef8636", "#519e3e", "#c53a32", "#8d69b8", "#84584e", "#d57dbe", "#7f7f7f"]


def _subsample(idx: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return idx if idx.size <= MAX_POINTS else np.sort(rng.choice(idx, MAX_POINTS, replace=False))


def scatter(tree, idx, colours, names, title, path, labels=None, seed=0):
    """A scatter of the centres of the leaves ``idx``, 3-D for n >= 3 (first three axes), 2-D for n = 2."""
    idx = np.asarray(idx)
    if idx.size > MAX_POINTS:  # subsample the leaves and their colours together
        keep = np.sort(np.random.default_rng(seed).choice(idx.size, MAX_POINTS, replace=False))
        if np.ndim(colours) and len(colours) == idx.size:
            colours = np.asarray(colours)[keep]
        idx = idx[keep]
    scatter_points(tree.centres(idx), colours, names, title, path, labels)
    return idx


def fill(tree, idx, colour_of, names, title, path, labels=None, seed=0):
    """The leaves ``idx`` coloured by ``colour_of(leaves)``: half the points uniform in their union
    (a leaf drawn in proportion to its volume, a point uniform in it), so that a solid shows as
    one (with one dot a leaf, a five-bar's large leaves had left its W looking mostly empty);
    half at the centres of leaves drawn alike, so that thin sets of small leaves (S, W's
    boundary, a thin aspect) show too. 3-D for n >= 3 (first three axes), 2-D for n = 2."""
    idx = np.asarray(idx)
    rng = np.random.default_rng(seed)
    if idx.size:
        v = tree.volumes(idx)
        solid = idx[rng.choice(idx.size, MAX_POINTS // 2, p=v / v.sum())]
        thin = idx[rng.choice(idx.size, min(idx.size, MAX_POINTS // 2), replace=False)]
        lo, hi = tree.bounds(solid)
        points = np.concatenate([lo + rng.random(lo.shape) * (hi - lo), tree.centres(thin)])
        colours = np.concatenate([colour_of(solid), colour_of(thin)])
    else:
        points, colours = np.empty((0, tree.n)), "#202020"
    scatter_points(points, colours, names, title, path, labels)


def q_points(js, count: int, seed: int):
    """``count`` joint vectors uniform in the joint box and their domain (-1 band, -2 outside)."""
    q = js.lo + np.random.default_rng(seed).random((count, js.n)) * js.span
    return q, js.locate(q)


def q_section_image(js, values: np.ndarray, axes: tuple[int, int], at: dict[int, float], band: int, resolution: int = 500):
    """A 2-D section of the joint space: values[domain] at each pixel, ``band`` in the band."""
    i, j = axes
    u = js.lo[i] + (np.arange(resolution) + 0.5) * js.span[i] / resolution
    v = js.lo[j] + (np.arange(resolution) + 0.5) * js.span[j] / resolution
    U, V = np.meshgrid(u, v)
    P = np.zeros((U.size, js.n))
    P[:, i], P[:, j] = U.ravel(), V.ravel()
    for k, val in at.items():
        P[:, k] = val
    d = js.locate(P)
    out = np.where(d >= 0, lookup(values, d, band), band)
    return out.reshape(resolution, resolution), (js.lo[i], js.hi[i], js.lo[j], js.hi[j])


def scatter_points(c, colours, names, title, path, labels=None):
    """A scatter of points (M, n), 3-D for n >= 3 (first three axes), 2-D for n = 2."""
    fig = plt.figure(figsize=(7, 6))
    if c.shape[1] >= 3:
        ax = fig.add_subplot(projection="3d")
        ax.scatter(c[:, 0], c[:, 1], c[:, 2], c=colours, s=1.5, marker=".", linewidths=0)
        ax.set_zlabel(names[2])
    else:
        ax = fig.add_subplot()
        ax.scatter(c[:, 0], c[:, 1], c=colours, s=2, marker="s", linewidths=0)
        ax.set_aspect("equal")
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.set_title(title)
    if labels:
        for text, colour in labels:
            ax.plot([], [], "s", color=colour, label=text)
        ax.legend(loc="upper left", fontsize=7, markerscale=1.5)
    fig.tight_layout()
    fig.savefig(path, dpi=110, pil_kwargs=PNG)
    plt.close(fig)


def section(tree, values: np.ndarray, axes: tuple[int, int], at: dict[int, float], resolution: int = 500):
    """A 2-D section of a tree: the value of the leaf holding each pixel, (resolution, resolution).

    ``values`` has one entry per leaf; pixels outside the tree get -1. ``at`` fixes the other
    axes: {axis index: value}.
    """
    i, j = axes
    u = np.linspace(tree.lo[i], tree.hi[i], resolution, endpoint=False) + (tree.hi[i] - tree.lo[i]) / (2 * resolution)
    v = np.linspace(tree.lo[j], tree.hi[j], resolution, endpoint=False) + (tree.hi[j] - tree.lo[j]) / (2 * resolution)
    U, V = np.meshgrid(u, v)
    P = np.zeros((U.size, tree.n))
    P[:, i], P[:, j] = U.ravel(), V.ravel()
    for k, val in at.items():
        P[:, k] = val
    leaf = tree.locate(P)
    out = lookup(values, leaf)
    return out.reshape(resolution, resolution), (tree.lo[i], tree.hi[i], tree.lo[j], tree.hi[j])


def _section_figure(img, extent, cmap, names, title, path, legend):
    fig, ax = plt.subplots(figsize=(6.5, 6))
    ax.imshow(img, origin="lower", extent=extent, cmap=cmap, vmin=-0.5, vmax=cmap.N - 0.5,
              interpolation="nearest", aspect="auto")
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.set_title(title)
    for text, colour in legend:
        ax.plot([], [], "s", color=colour, label=text)
    if legend:
        ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110, pil_kwargs=PNG)
    plt.close(fig)


def figures(analysis, folder: str | Path, w_section: dict | None = None, q_section: dict | None = None,
            fork: bool = False) -> list[Path]:
    """Write the figures of an analysis into ``folder``; returns their paths.

    ``w_section`` and ``q_section`` fix the section planes by symbol name, e.g.
    ``{"phi": 0.0}`` and ``{"rho1": 14.98}``; by default the middle of the last pose axis and
    of the first joint. With ``fork`` (where the system has it), a forked process draws the
    regions' and domains' figures (`domain_figures`) beside this one: the command line's
    figures in about half the time on two cores; they are drawn here if that process fails.
    """
    check_sections(analysis.robot, w_section, q_section, ("w_section", "q_section"))   # before any drawing
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    beside = fork_drawing(lambda: domain_figures(analysis, folder, w_section, q_section)) if fork else None
    try:
        out = _pose_and_joint_figures(analysis, folder, w_section, q_section)
    except BaseException:
        if beside is not None:
            beside.cancel()
        raise
    drawn = beside.wait() if beside is not None else None
    return out + (drawn if drawn is not None else domain_figures(analysis, folder, w_section, q_section))


def _pose_and_joint_figures(analysis, folder: Path, w_section=None, q_section=None) -> list[Path]:
    """The paper's Figures 2, 3, 5 and 6 and the sections of W and Q."""
    robot, ws, js, asp = analysis.robot, analysis.workspace, analysis.joint_space, analysis.aspects
    pose_names = [s.name for s in robot.pose]
    joint_names = [s.name for s in robot.joints]
    out = []
    seed = analysis.options.seed

    # Figure 2: the joint space, coloured by the number of DKM solutions (points uniform in the box)
    max_count = int(max(js.counts.max(initial=0), 1))
    sol_cmap = plt.get_cmap("viridis", max_count + 1)
    path = folder / "joint_space.png"
    q, dom = q_points(js, MAX_POINTS * 2, seed)
    cnt = np.where(dom >= 0, lookup(js.counts, dom, -1), -1)
    show = (cnt > 0) | (dom == -1)
    palette = np.array([matplotlib.colors.to_hex(sol_cmap(k)) for k in range(max_count + 1)])
    colours = np.where(cnt[show] < 0, "#202020", palette[np.maximum(cnt[show], 0)])
    measured = sorted(int(k) for k in np.unique(js.counts) if k > 0)
    scatter_points(q[show], colours, joint_names, "Q = g(W): joint vectors by number of DKM solutions", path,
                   labels=[(counted(k, "solution"), matplotlib.colors.to_hex(sol_cmap(k))) for k in measured]
                   + [("band around g(S)", "#202020")])
    out.append(path)

    # Figure 3: the workspace by class
    path = folder / "workspace.png"
    fill(ws.tree, np.flatnonzero(ws.in_w), lambda k: np.array(CLASS_COLOURS)[ws.cls[k]], pose_names,
         "Workspace W: leaves by class", path,
         labels=[(CLASS_NAMES[k], CLASS_COLOURS[k]) for k in (INSIDE_POS, INSIDE_NEG, SINGULAR, LIMIT)], seed=seed)
    out.append(path)

    # Figure 5: the type-2 singular surface
    path = folder / "singular.png"
    scatter(ws.tree, ws.singular, "#202020", pose_names, "Type-2 singular leaves (det A = 0)", path, seed=seed)
    out.append(path)

    # Figure 6: the aspects
    lab = asp.label
    path = folder / "aspects.png"
    fill(ws.tree, np.flatnonzero(lab >= 0), lambda k: np.array(ASPECT_COLOURS)[lab[k] % len(ASPECT_COLOURS)],
         pose_names, f"{len(asp.aspects)} aspects", path,
         labels=[(f"WA{a.id + 1} (det A {'>' if a.sign > 0 else '<'} 0)", ASPECT_COLOURS[a.id % len(ASPECT_COLOURS)])
                 for a in asp.aspects], seed=seed)
    out.append(path)

    # sections
    axes, at, text = pose_section(robot, w_section)
    values = np.where(lab >= 0, lab, np.where(ws.in_w, len(ASPECT_COLOURS), len(ASPECT_COLOURS) + 1))
    img, extent = section(ws.tree, values, axes, at)
    img = np.where(img < 0, len(ASPECT_COLOURS) + 1, img)
    cmap = ListedColormap(ASPECT_COLOURS + ["#202020", "#ffffff"])
    path = folder / "workspace_section.png"
    _section_figure(img, extent, cmap, [pose_names[a] for a in axes],
                    f"W section {text}: aspects; black: singular and boundary leaves" if text else "W: aspects",
                    path, [(f"WA{a.id + 1}", ASPECT_COLOURS[a.id % len(ASPECT_COLOURS)]) for a in asp.aspects])
    out.append(path)

    axes, at, text = joint_section(robot, q_section)
    img, extent = q_section_image(js, np.maximum(js.counts, 0), axes, at, band=-1)
    colours = ["#202020"] + [matplotlib.colors.to_hex(sol_cmap(k)) for k in range(max_count + 1)]
    path = folder / "joint_section.png"
    _section_figure(img + 1, extent, ListedColormap(colours), [joint_names[a] for a in axes],
                    f"Q section {text}: number of DKM solutions; black: g(S)" if text else "Q: number of DKM solutions",
                    path, [(counted(k, "solution"), colours[k + 1])
                           for k in sorted(set(np.maximum(js.counts, 0).tolist()))])
    out.append(path)
    return out


def _palette(k: int) -> np.ndarray:
    cmap = plt.get_cmap("tab20")
    return np.array([matplotlib.colors.to_hex(cmap(i % 20)) for i in range(max(k, 1))])


def domain_figures(analysis, folder: Path, w_section=None, q_section=None) -> list[Path]:
    """The paper's Figures 9 to 13 and sections of the regions and domains."""
    robot, ws, js, d = analysis.robot, analysis.workspace, analysis.joint_space, analysis.domains
    pose_names = [s.name for s in robot.pose]
    joint_names = [s.name for s in robot.joints]
    seed = analysis.options.seed
    out = []
    rng = lambda: np.random.default_rng(seed)
    asp = analysis.aspects.label

    # Figure 9: the singular surface and the characteristic surface of the first aspect
    sc = np.flatnonzero((analysis.image_domain == -1) & (asp == 0))
    sing = _subsample(ws.singular, rng())
    sc = _subsample(sc, rng())
    idx = np.concatenate([sing, sc])
    colours = np.array(["#202020"] * len(sing) + ["#d62728"] * len(sc))
    path = folder / "characteristic.png"
    scatter(ws.tree, idx, colours, pose_names, "Singular surface S (black) and S_c of WA1 (red)", path,
            labels=[("S", "#202020"), ("S_c(WA1)", "#d62728")], seed=seed)
    out.append(path)

    # Figure 10: basic regions; Figure 12: uniqueness domains
    pal = _palette(max(len(d.regions), len(d.uniqueness_domains)))
    for name, labels, title in (("basic_regions", d.region, f"{len(d.regions)} basic regions"),
                                ("uniqueness_domains", d.uniqueness_domain, f"{len(d.uniqueness_domains)} uniqueness domains")):
        path = folder / f"{name}.png"
        fill(ws.tree, np.flatnonzero(labels >= 0), lambda k, labels=labels: pal[labels[k] % len(pal)], pose_names,
             title, path, seed=seed)
        out.append(path)

    # Figure 11: the basic components in Q, coloured by joint-space domain
    dom_ids = [jd.id for jd in d.joint_domains if jd.solutions > 0]
    dpal = _palette(len(dom_ids))
    colour_of = {k: dpal[n] for n, k in enumerate(dom_ids)}
    q, dom = q_points(js, MAX_POINTS * 2, seed)
    show = np.isin(dom, dom_ids)
    path = folder / "basic_components.png"
    scatter_points(q[show], np.array([colour_of[int(k)] for k in dom[show]]), joint_names,
                   f"{len(dom_ids)} joint-space domains (coincident basic components)", path,
                   labels=[(f"D{jd.id}: {counted(jd.solutions, 'solution')}", colour_of[jd.id])
                           for jd in d.joint_domains if jd.id in colour_of])
    out.append(path)

    # Figure 13: the regions of the domain with the most solutions
    if d.joint_domains:
        top = max(d.joint_domains, key=lambda jd: (jd.solutions, jd.volume))
        path = folder / "top_domain_regions.png"
        fill(ws.tree, np.flatnonzero(np.isin(d.region, top.regions)), lambda k: pal[d.region[k] % len(pal)],
             pose_names, f"The {top.solutions} basic regions over D{top.id}", path, seed=seed)
        out.append(path)

    # sections
    axes, at, text = pose_section(robot, w_section)
    for name, labels in (("uniqueness_section", d.uniqueness_domain), ("regions_section", d.region)):
        img, extent = section(ws.tree, np.where(labels >= 0, labels % len(pal), len(pal)), axes, at)
        img = np.where(img < 0, len(pal) + 1, img)
        cmap = ListedColormap(list(pal) + ["#202020", "#ffffff"])
        path = folder / f"{name}.png"
        _section_figure(img, extent, cmap, [pose_names[a] for a in axes],
                        f"W section {text}: {name.split('_')[0]}; black: S and S_c" if text else name,
                        path, [])
        out.append(path)
    axes, at, text = joint_section(robot, q_section)
    # domains in colour, the band around g(S) black, components outside Q (no solution) white
    value = np.array([dom_ids.index(k) if k in dom_ids else len(dom_ids) + 1 for k in range(len(js.counts))])
    img, extent = q_section_image(js, value, axes, at, band=len(dom_ids))
    path = folder / "domains_section.png"
    _section_figure(img, extent, ListedColormap(list(dpal[:len(dom_ids)]) + ["#202020", "#ffffff"]),
                    [joint_names[a] for a in axes],
                    f"Q section {text}: joint-space domains; black: g(S)" if text else "Q: joint-space domains", path,
                    [(f"D{jd.id}: {counted(jd.solutions, 'solution')}", colour_of[jd.id]) for jd in d.joint_domains
                     if jd.id in colour_of])
    out.append(path)
    return out


def path_figure(analysis, path, file: str | Path) -> Path:
    """A trajectory in W over its aspect's leaves, and q(t) in Q among the leaves of the band around g(S)."""
    robot, ws, js = analysis.robot, analysis.workspace, analysis.joint_space
    pose_names = [s.name for s in robot.pose]
    joint_names = [s.name for s in robot.joints]
    rng = np.random.default_rng(analysis.options.seed)
    leaf = ws.tree.locate(path.start[None])[0]
    aspect = analysis.aspects.label[leaf]
    fig = plt.figure(figsize=(12, 5.5))
    three = robot.n >= 3
    idx = np.flatnonzero(analysis.aspects.label == aspect)
    idx = idx if idx.size <= 20000 else rng.choice(idx, 20000, replace=False)
    q, dom = q_points(js, 400_000, analysis.options.seed)
    band = q[dom == -1][:20000]
    panels = [(ws.tree.centres(idx), wrap_pose(robot, path.poses), pose_names, f"the path in W, in WA{aspect + 1}"),
              (band, path.q, joint_names, "q(t) = g(X(t)); grey: the band around g(S)")]
    for k, (c, curve, names, title) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d" if three else None)
        coords = [c[:, d] for d in range(min(3, robot.n))]
        ax.scatter(*coords, s=1.5, c="#999999", marker=".", linewidths=0, alpha=0.5)
        ax.plot(*[curve[:, d] for d in range(min(3, robot.n))], color="#d62728", lw=1.5)
        ax.scatter(*[curve[[0, -1], d] for d in range(min(3, robot.n))], color="k", s=20)
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        if three:
            ax.set_zlabel(names[2])
        ax.set_title(title)
    fig.tight_layout()
    fig.savefig(file, dpi=110, pil_kwargs=PNG)
    plt.close(fig)
    return Path(file)


def cusp_figure(analysis, curve_q: np.ndarray, cusps, file: str | Path) -> Path:
    """The section's joint-space domains, the image of the singular surface as points, and the cusps."""
    robot, js = analysis.robot, analysis.joint_space
    joint_names = [s.name for s in robot.joints]
    axes, at, text = joint_section(robot, cusps.section, "section")
    img, extent = q_section_image(js, js.counts, axes, at, band=-1)
    fig, ax = plt.subplots(figsize=(6.5, 6))
    ax.imshow(np.where(img < 0, np.nan, img), origin="lower", extent=extent, cmap="Pastel1", aspect="auto",
              interpolation="nearest")
    ax.scatter(curve_q[:, axes[0]], curve_q[:, axes[1]], s=0.5, c="#202020", label="g(S)")
    ax.scatter(cusps.q[:, axes[0]], cusps.q[:, axes[1]], s=60, facecolors="none", edgecolors="#d62728",
               linewidths=2, label=f"{len(cusps.q)} cusp points")
    ax.set_xlabel(joint_names[axes[0]])
    ax.set_ylabel(joint_names[axes[1]])
    ax.set_title(f"section {text}: the singular curve and its cusps")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(file, dpi=110, pil_kwargs=PNG)
    plt.close(fig)
    return Path(file)
