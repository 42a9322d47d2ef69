"""The result of an analysis: one value holding the trees, the aspects, the checks and the timings.

An `Analysis` prints a summary a researcher can paste into a paper (`summary_text`), gives
the same as JSON (`summary`), and is saved as ``analysis.npz`` (the arrays) and
``analysis.json`` (the rest), both written atomically, and loaded back without recomputing.
Every count it reports is measured: a joint-space domain's solutions by the DKM at joint
vectors inside it, its regions by the sheets of solutions over it; where steps disagree,
`problems` says so and the command line exits with a distinct code.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .model.errors import InputError, counted
from .model.loader import load_robot
from .model.robot import Robot
from .numerics.cache import atomic_write_json, save_npz_atomic
from .options import Options
from .sets.aspects import Aspects
from .sets.domains import Domains
from .sets.jointspace import JointSpace
from .sets.workspace import CLASS_NAMES, INSIDE_NEG, INSIDE_POS, SINGULAR, Workspace

__all__ = ["Analysis", "FORMAT_VERSION"]

FORMAT_VERSION = 5
ROBOT_FILE = "robot.json"   # beside a saved analysis (``analyse --out``, sweeps): the robot file and geometry

# disagreements between the steps that no resolution explains: the analysis contradicts itself
CONTRADICTIONS = ("regions_differ_from_dkm_count", "sheets_differ_from_dkm_count", "fragment_holds_two_regions",
                  "orbit_spans_aspects", "sheet_in_two_aspects")


def _component_name(c: int) -> str:
    """A component of W's leaves before a join: the aspect WA<c + 1> or the speck <-2 - c>."""
    return f"WA{c + 1}" if c >= 0 else f"speck {-2 - c}"


def _r(v: float) -> float:
    """Volumes rounded to 10 significant digits: the summary reads the same on every machine."""
    return float(f"{v:.10g}")


@dataclass(frozen=True, eq=False)
class Analysis:
    """Everything `analyse` computed for one robot and one set of options."""
    robot: Robot
    options: Options
    workspace: Workspace
    aspects: Aspects
    joint_space: JointSpace
    image_domain: np.ndarray   # (N,) per W leaf: the domain of its image; -1 S_c, -2 not in an aspect
    domains: Domains
    sheets_summary: dict
    checks: dict
    timings: dict = field(default_factory=dict)
    pieces: int = 0
    necks: dict = field(default_factory=dict)

    # --- measures -------------------------------------------------------------------------
    def shares(self) -> dict:
        """The share of W in neither aspect, and of Q in no domain (from the cells, and from the
        check samples: joint vectors with a DKM solution that fall in the band)."""
        ws, js = self.workspace, self.joint_space
        vol_w = ws.volume()
        in_aspects = sum(a.volume for a in self.aspects.aspects) + sum(a.volume for a in self.aspects.specks)
        c = self.checks
        return {"w_in_neither_aspect": _r(1 - in_aspects / vol_w) if vol_w else 0.0,
                "q_band_cells": _r(js.band_volume() / js.reachable_volume()) if js.reachable_volume() else 0.0,
                "q_in_no_domain_sampled": _r(c["in_band_and_q"] / c["in_q"]) if c.get("in_q") else 0.0}

    def w_on_pose_box_faces(self) -> list[str]:
        """The faces of the pose box (non-periodic axes) that leaves certainly inside W touch, as
        'x = -6'; empty when the box holds W, as the analysis assumes."""
        ws, robot = self.workspace, self.robot
        inside = np.flatnonzero(np.isin(ws.cls, (INSIDE_POS, INSIDE_NEG, SINGULAR)))
        lo, hi = ws.tree.bounds(inside)
        out = []
        for i, (s, (a, b)) in enumerate(zip(robot.pose, robot.pose_bounds)):
            if robot.periods[i] is not None:
                continue
            out += [f"{s.name} = {v:g}" for v, touch in ((a, lo[:, i] <= a), (b, hi[:, i] >= b)) if touch.any()]
        return out

    def unresolved(self) -> dict[int, str]:
        """Per aspect id, why its uniqueness domains (a minimum over the region adjacency tracked
        across g(S)) are not proven minimal at this depth: above their lower bound, pairs of its
        regions whose territories touch in W but that no tracked solution crossed between (a
        missed adjacency can only lower the minimum); and for every aspect, basic regions that
        lie in no aspect (an aspect too thin for W's leaves: it may hold them). Empty where
        nothing is unresolved."""
        d = self.domains
        out: dict[int, list[str]] = {}
        aspect_of = {r.id: r.aspect for r in d.regions}
        # the aspects whose partition was searched to the end (those with regions, exact)
        searched = [a.id for a in self.aspects.aspects if d.exact[a.id] and any(r.aspect == a.id for r in d.regions)]
        above = {a for a in searched if len([u for u in d.uniqueness_domains if u.aspect == a]) > d.lower_bound[a]}
        pairs = [p for item in d.disagreements if item["kind"] == "adjacency_only_on_w_side" for p in item["pairs"]]
        for a in sorted(above):   # (a pair counts in the partition of the aspect that holds both regions)
            k = sum(1 for p in pairs if aspect_of.get(p[0]) == aspect_of.get(p[1]) == a)
            if k:
                out.setdefault(a, []).append(f"{counted(k, 'pair')} of its regions adjacent in W but not "
                                             "crossed between by the solutions tracked across g(S)")
        lost = self.regions_in_no_aspect()
        for a in searched if lost else []:
            out.setdefault(a, []).append(f"{counted(len(lost), 'basic region')} over "
                                         f"{', '.join(sorted({f'D{r.domain}' for r in lost}))} in no aspect")
        return {a: "; ".join(v) for a, v in sorted(out.items())}

    def regions_in_no_aspect(self) -> list:
        """The basic regions whose solutions lie in no aspect found (in W's singular band, or in an
        aspect too thin for W's leaves, kept apart as a speck or not found)."""
        return [r for r in self.domains.regions if r.aspect < 0]

    def notes(self) -> list[str]:
        """What the W side does not resolve at this depth (regions too thin for its leaves, hence
        adjacencies it cannot see), and what is a finding rather than a contradiction (a loop that
        permutes sheets: Theorem 1's gap): reported, with where it lies."""
        return ["; ".join(f"{k} {v}" for k, v in item.items())
                for item in self.domains.disagreements if item["kind"] not in CONTRADICTIONS]

    def problems(self) -> list[str]:
        """What the steps say about each other that is not as it should be: empty when the analysis
        is consistent. Each item is one sentence."""
        out = []
        d, c = self.domains, self.checks
        if self.workspace.volume() == 0:
            out.append("W is empty: no leaf of the pose box holds a pose where the IKM is real (every leg "
                       "reaching) in this mode; check the geometry, the pose box and the joint limits")
        elif not d.joint_domains:
            out.append("no joint-space domain with solutions was found")
        if c["checked"] == 0:
            out.append("the checks ran on no joint vector outside the band")
        for k in ("count_mismatch", "wrong_domain", "two_in_one_region", "two_in_one_uniqueness_domain",
                  "w_q_disagreement"):
            if c[k]:
                out.append(f"checks: {c[k]} joint vectors with {k.replace('_', ' ')} (by domain: {c['by_domain'][k]})")
        for item in d.disagreements:
            if item["kind"] in CONTRADICTIONS:
                out.append("inventory: " + ", ".join(f"{k} {v}" for k, v in item.items()))
        for jd in d.joint_domains:
            if jd.solutions and not any(r.domain == jd.id for r in d.regions):
                out.append(f"D{jd.id} has {jd.solutions} DKM solutions but no basic region")
        count_of = {jd.id: jd.solutions for jd in d.joint_domains}
        for k in self.necks.get("joined", []):
            want = count_of.get(k["into"])
            if k["dkm_counts_along"] != [want]:
                out.append(f"neck D{k['domains'][0]}-D{k['domains'][1]}: the DKM counts {k['dkm_counts_along']} along "
                           f"its certified path, the joined domain D{k['into']} has {want}")
        faces = self.w_on_pose_box_faces()
        if faces:
            out.append(f"W reaches the pose box's faces {', '.join(faces)}: the box cuts the workspace, and the "
                       "images of its faces would bound Q where the robot has no boundary; enlarge pose_box")
        tiny = [a for a in self.aspects.aspects if a.leaves <= 1]
        if tiny:
            out.append(f"{len(tiny)} aspects of a single leaf: the tree is too coarse")
        return out

    # --- summaries ------------------------------------------------------------------------
    def summary(self) -> dict:
        """The summary as a JSON-ready dict (``summary.json``)."""
        ws, js, d = self.workspace, self.joint_space, self.domains
        lo, hi = ws.volume_bounds()
        return {
            "robot": self.robot.name,
            "mode": self.robot.mode, "mode_branches": list(self.robot.modes[self.robot.mode]),
            "robot_fingerprint": self.robot.fingerprint(),
            "pose": [s.name for s in self.robot.pose],
            "joints": [s.name for s in self.robot.joints],
            "options": asdict(self.options),
            "workspace": {
                "volume": _r(ws.volume()), "volume_bounds": [_r(lo), _r(hi)], "leaves": len(ws.tree),
                "leaves_by_class": {name: int((ws.cls == k).sum()) for k, name in enumerate(CLASS_NAMES)},
                "type2_singular_leaves": int(len(ws.singular)),
                "type1_singular_leaves": int(len(ws.type1_singular)),
                "undecided_leaves": int(ws.undecided.sum()),
            },
            "joint_space": {
                "volume": _r(js.reachable_volume()), "box_volume": _r(js.box_volume()),
                "levels": [js.coarse, js.fine], "band_cells": js.band_cells, "band_volume": _r(js.band_volume()),
                "singular_pieces": self.pieces, "mixed_blocks": int(len(js.blocks)),
                "components": int(js.n_domains),
            },
            "shares": self.shares(),
            "aspects": [_aspect_json(a) for a in self.aspects.aspects],
            "aspect_specks": [_aspect_json(a) for a in self.aspects.specks],
            "characteristic_leaves": int(((self.image_domain == -1) & (self.aspects.label >= 0)).sum()),
            "joint_space_domains": [{"id": j.id, "solutions": j.solutions,
                                     "solutions_per_aspect": list(j.solutions_per_aspect),
                                     "regions": list(j.regions), "regions_per_aspect": list(j.regions_per_aspect),
                                     "volume": _r(j.volume), "clean_volume": _r(j.clean_volume),
                                     "count_disagreements": j.count_disagreements} for j in d.joint_domains],
            "domain_specks": {"count": len(d.specks), "volume": _r(sum(s[2] for s in d.specks))},
            "basic_regions": [{"id": r.id, "aspect": r.aspect, "domain": r.domain, "sheets": list(r.sheets),
                               "volume": _r(r.volume), "leaves": r.leaves, "fragments": r.fragments}
                              for r in d.regions],
            "region_adjacency": [list(p) for p in d.adjacency],
            "region_adjacency_w_side": [list(p) for p in d.w_adjacency],
            "uniqueness_domains": [{"id": u.id, "aspect": u.aspect, "regions": list(u.regions),
                                    "volume": _r(u.volume)} for u in d.uniqueness_domains],
            "uniqueness_lower_bound": list(d.lower_bound),
            "uniqueness_exact": list(d.exact),
            "uniqueness_unresolved": {f"WA{a + 1}": why for a, why in sorted(self.unresolved().items())},
            "fragments": {"labelled": d.fragments, "joined_by_continuation": dict(d.joined)},
            "necks": self.necks,
            "sheets": self.sheets_summary,
            "disagreements": list(d.disagreements),
            "notes": self.notes(),
            "problems": self.problems(),
            "checks": self.checks,
            "timings": dict(self.timings),
        }

    def summary_text(self) -> str:
        """A short summary, the same for the same robot, options and seed (no timings)."""
        r, o, ws, js, d = self.robot, self.options, self.workspace, self.joint_space, self.domains
        s = self.summary()
        w, q, sh = s["workspace"], s["joint_space"], s["shares"]
        mode = f", working {r.mode_name} of {len(r.modes)}" if r.mode_name else ""
        lines = [f"robot {r.name}{mode}: {r.n} DOF, pose ({', '.join(s['pose'])}), joints ({', '.join(s['joints'])})",
                 f"options: W depth {o.depth} ({1 << o.depth} cells per axis), {o.w_singular_depth()} around S, "
                 f"{o.sc_depth()} around S_c; joint grid {1 << js.fine} cells per axis around g(S); seed {o.seed}",
                 f"workspace W: volume {w['volume']:.6g} (certified {w['volume_bounds'][0]:.6g} .. "
                 f"{w['volume_bounds'][1]:.6g}), {w['leaves']:,} leaves",
                 f"  type-2 singular leaves {w['type2_singular_leaves']:,}, type-1 singular leaves "
                 f"{w['type1_singular_leaves']:,}; W in neither aspect {100 * sh['w_in_neither_aspect']:.2f} %",
                 f"joint space Q: volume {q['volume']:.6g} of the joint box {q['box_volume']:.6g} "
                 f"({100 * q['volume'] / q['box_volume']:.1f} %); g(S) covered by {q['band_cells']:,} fine cells "
                 f"from {q['singular_pieces']:,} pieces of S",
                 f"  Q in no domain: {100 * sh['q_band_cells']:.2f} % by cells, {100 * sh['q_in_no_domain_sampled']:.2f} % "
                 f"of the sampled joint vectors with a solution"]
        total = ws.volume()
        lines.append(f"aspects: {len(self.aspects.aspects)}")
        for a in self.aspects.aspects:
            lines.append(f"  WA{a.id + 1}: det A {'>' if a.sign > 0 else '<'} 0, volume {a.volume:.6g} "
                         f"({100 * a.volume / total:.1f} % of W), {a.leaves:,} leaves")
        if self.aspects.specks:
            lines.append(f"  aspect specks (below {100 * o.speck_fraction:g} % of W, kept apart): "
                         f"{len(self.aspects.specks)}, volume {sum(a.volume for a in self.aspects.specks):.3g}")
        joins = self.sheets_summary.get("aspect_joins")
        if joins and joins["segments"]:
            lines.append(f"  joined across passages too thin for W's leaves: {len(joins['joined'])} groups (ids before the join: "
                         f"{'; '.join('+'.join(_component_name(c) for c in g) for g in joins['joined']) or 'none'}), "
                         f"by {joins['certified']:,} of {joins['segments']:,} pose segments certified in W - S along the "
                         "sheets found in two aspects")
        by_count: dict[int, list[float]] = {}
        for jd in d.joint_domains:
            by_count.setdefault(jd.solutions, []).append(jd.volume)
        lines.append(f"joint-space domains: {len(d.joint_domains)}; by DKM count (measured): "
                     + ", ".join(f"{k}: {len(v)} (volume {sum(v):.4g})" for k, v in sorted(by_count.items())))
        sp = s["domain_specks"]
        if sp["count"]:
            lines.append(f"  domain specks (below {100 * o.speck_fraction:g} % of Q, kept apart, not counted): "
                         f"{sp['count']}, volume {sp['volume']:.3g}")
        for jd in d.joint_domains:
            mark = "" if jd.regions_per_aspect == jd.solutions_per_aspect else \
                f"  <- {'+'.join(map(str, jd.regions_per_aspect))} regions"
            by_aspect = ("no aspect" if not jd.solutions_per_aspect else
                         "by aspect not measured: solutions in W's singular band" if min(jd.solutions_per_aspect) < 0
                         else f"{' + '.join(map(str, jd.solutions_per_aspect))} by aspect")
            lines.append(f"  D{jd.id}: {counted(jd.solutions, 'solution')} ({by_aspect}), "
                         f"{counted(len(jd.regions), 'basic region')}, "
                         f"volume {jd.volume:.4g}{mark}")
        nk = self.necks
        if nk.get("pairs_tried"):
            joined_txt = "; ".join(f"D{a} and D{b} (ids before the join) into D{k['into']}, by a path from "
                                   f"({', '.join(f'{v:.4g}' for v in k['start'])}) to "
                                   f"({', '.join(f'{v:.4g}' for v in k['end'])})"
                                   for k in nk["joined"] for a, b in [k["domains"]])
            lines.append(f"necks: {nk['pairs_tried']} pairs of domains with equal counts close across the band, "
                         f"{nk['segments_tried']} segments tried; {len(nk['joined'])} joined by a certified path"
                         + (f": {joined_txt}" if joined_txt else ""))
        per_aspect = [sum(1 for x in d.regions if x.aspect == a.id) for a in self.aspects.aspects]
        joined = sum(d.joined.values())
        split = f"{' + '.join(map(str, per_aspect))} by aspect" if per_aspect else "no aspect"
        lines.append(f"basic regions: {len(d.regions)} ({split}), from the sheets "
                     f"of solutions over each domain; W side: {d.fragments} fragments of WA - S_c"
                     + (f", {joined} joined by continuation" if joined else ""))
        lines.append(f"region adjacency across S_c: {len(d.adjacency)} pairs (tracked across g(S)); "
                     f"W side: {len(d.w_adjacency)}")
        unresolved = self.unresolved()
        for a, held in zip(self.aspects.aspects, per_aspect):
            groups = [u for u in d.uniqueness_domains if u.aspect == a.id]
            if not held:   # nothing to partition: no minimum to claim
                lines.append(f"uniqueness domains in WA{a.id + 1}: 0 (no basic region in this aspect)")
                continue
            met = len(groups) == d.lower_bound[a.id]
            claim = ("not proven minimal: too large for the exact search" if not d.exact[a.id] else
                     "exact minimum" if a.id not in unresolved else
                     f"the minimum over the regions and adjacency found, not proven: {unresolved[a.id]}")
            lines.append(f"uniqueness domains in WA{a.id + 1}: {len(groups)} (lower bound {d.lower_bound[a.id]}, "
                         f"{'met' if met else 'not met'}; {claim})")
        lines.append(f"uniqueness domains: {len(d.uniqueness_domains)}")
        c = self.checks
        lines.append(f"checks on {c['samples']:,} joint vectors uniform in the joint box ({c['checked']:,} in domains, "
                     f"{c['in_band']} in the band, {c['in_specks']} in specks): "
                     + ", ".join(f"{k.replace('_', ' ')} {c[k]}" for k in
                                 ("count_mismatch", "wrong_domain", "two_in_one_region",
                                  "two_in_one_uniqueness_domain", "w_q_disagreement", "unresolved")))
        notes = self.notes()
        if notes:
            lines.append(f"notes ({len(notes)}): what this depth does not resolve, and findings")
            lines += [f"  - {x}" for x in notes]
        problems = self.problems()
        lost = len(self.regions_in_no_aspect())
        pending = [f"{counted(lost, 'basic region')} in no aspect"] if lost else []
        if unresolved:
            pending.append(f"the uniqueness domains in {', '.join(f'WA{a + 1}' for a in unresolved)}")
        lines.append("consistency: " + ("every count confirmed, no contradiction" if not problems else
                                        f"{len(problems)} PROBLEMS:")
                     + (f"; not resolved at this depth: {' and '.join(pending)} (a finer preset)"
                        if pending and not problems else ""))
        lines += [f"  ! {p}" for p in problems]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"Analysis({self.robot.name!r}, depth {self.options.depth})\n" + self.summary_text()

    # --- storage --------------------------------------------------------------------------
    def save(self, folder: str | Path) -> None:
        """Write ``analysis.npz`` and ``analysis.json`` into ``folder`` (atomically); each part
        writes its own arrays and JSON."""
        folder = Path(folder)
        arrays = {**self.workspace.arrays(), **self.joint_space.arrays(), **self.aspects.arrays(),
                  **self.domains.arrays(), "image_domain": self.image_domain}
        save_npz_atomic(folder / "analysis.npz", **arrays)
        meta = {"format": FORMAT_VERSION, "robot": self.robot.name, "mode": self.robot.mode,
                "robot_fingerprint": self.robot.fingerprint(),
                "options": asdict(self.options), **self.aspects.to_json(), "domains": self.domains.to_json(),
                "sheets": self.sheets_summary, "checks": self.checks, "timings": self.timings, "pieces": self.pieces,
                "necks": self.necks}
        atomic_write_json(folder / "analysis.json", meta)

    @classmethod
    def load(cls, folder: str | Path, robot: Robot | None = None) -> "Analysis":
        """Load a saved analysis; ``robot`` defaults to the robot file and geometry recorded beside it
        (``ROBOT_FILE``, written by ``analyse --out`` and by sweeps: a user's copy of a library robot
        too), else to the shipped robot of the saved name.

        Raises
        ------
        InputError
            If the files are missing or were written by another robot than ``robot``.
        """
        folder = Path(folder)
        try:
            meta = json.loads((folder / "analysis.json").read_text())
            data = np.load(folder / "analysis.npz")
        except (OSError, ValueError) as exc:
            raise InputError(f"{folder}: no saved analysis there ({exc})") from None
        if meta.get("format") != FORMAT_VERSION:
            raise InputError(f"{folder}: saved with format {meta.get('format')}, this analyser reads {FORMAT_VERSION}")
        robot = _saved_robot(folder, meta) if robot is None else robot
        if robot.fingerprint() != meta["robot_fingerprint"]:
            raise InputError(f"{folder}: saved for another robot (or geometry) than {robot.name!r}; "
                             "pass the robot it was computed for")
        with data:
            return cls(robot=robot, options=Options(**meta["options"]), workspace=Workspace.from_arrays(data),
                       aspects=Aspects.from_saved(data, meta), joint_space=JointSpace.from_arrays(data),
                       image_domain=np.asarray(data["image_domain"]), domains=Domains.from_saved(data, meta["domains"]),
                       sheets_summary=meta["sheets"], checks=meta["checks"], timings=meta.get("timings", {}),
                       pieces=meta.get("pieces", 0), necks=meta.get("necks", {}))


def _saved_robot(folder: Path, meta: dict) -> Robot:
    """The robot of the file and geometry in ``folder``/ROBOT_FILE, else (no record, or its file gone)
    the shipped robot of the saved name; `Analysis.load` checks its fingerprint either way."""
    try:
        spec = json.loads((folder / ROBOT_FILE).read_text())
        path, params, mode = Path(spec["robot_file"]), dict(spec.get("params", {})), int(spec.get("mode", 0))
    except (OSError, ValueError, KeyError, TypeError):   # no readable record: the saved name
        return load_robot(meta["robot"]).in_mode(meta.get("mode", 0))
    if not path.exists():
        return load_robot(meta["robot"]).in_mode(meta.get("mode", 0))
    return load_robot(path, **params).in_mode(mode)   # (a file that no longer loads says why)


def _aspect_json(a) -> dict:
    return {"id": a.id, "sign": a.sign, "volume": _r(a.volume), "leaves": a.leaves}
