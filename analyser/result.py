"""The result of an analysis: one value holding the trees, the aspects, the checks and the timings.

An `Analysis` prints a summary a researcher can paste into a paper (`summary_text`), gives
the same as JSON (`summary`), and is saved as ``analysis.npz`` (the arrays) and
``analysis.json`` (the rest), both written atomically, and loaded back without recomputing.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .model.errors import InputError
from .model.loader import load_robot
from .model.robot import Robot
from .numerics.cache import atomic_write_json, save_npz_atomic
from .options import Options
from .sets.aspects import Aspect, Aspects
from .sets.domains import Domains
from .sets.jointspace import JointSpace
from .sets.workspace import CLASS_NAMES, Workspace

__all__ = ["Analysis", "FORMAT_VERSION"]

FORMAT_VERSION = 3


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
    checks: dict
    timings: dict = field(default_factory=dict)

    # --- summaries ------------------------------------------------------------------------
    def summary(self) -> dict:
        """The summary as a JSON-ready dict (``summary.json``)."""
        ws, js = self.workspace, self.joint_space
        lo, hi = ws.volume_bounds()
        comp_vol = np.bincount(np.maximum(js.domain, 0), weights=js.tree.volumes() * (js.domain >= 0),
                               minlength=len(js.counts))
        return {
            "robot": self.robot.name,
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
                "volume": _r(js.volume()), "box_volume": _r(js.box_volume()), "leaves": len(js.tree),
                "singular_image_leaves": int(js.singular_image.sum()),
                "components": [{"id": k, "solutions": int(c), "volume": _r(v),
                                "count_disagreements": int(d)}
                               for k, (c, v, d) in enumerate(zip(js.counts, comp_vol, js.count_disagreements))],
            },
            "aspects": [_aspect_json(a) for a in self.aspects.aspects],
            "specks": [_aspect_json(a) for a in self.aspects.specks],
            "characteristic_leaves": int(((self.image_domain == -1) & (self.aspects.label >= 0)).sum()),
            **_domains_json(self.domains),
            "checks": self.checks,
            "timings": dict(self.timings),
        }

    def summary_text(self) -> str:
        """A short summary, the same for the same robot, options and seed (no timings)."""
        r, o, ws, js = self.robot, self.options, self.workspace, self.joint_space
        s = self.summary()
        w, q = s["workspace"], s["joint_space"]
        lines = [f"robot {r.name}: {r.n} DOF, pose ({', '.join(s['pose'])}), joints ({', '.join(s['joints'])})",
                 f"options: depth {o.depth} ({1 << o.depth} cells per axis) + {o.characteristic_levels} around S_c, "
                 f"joint depth {o.q_depth(r.n)}, seed {o.seed}",
                 f"workspace W: volume {w['volume']:.6g} (certified {w['volume_bounds'][0]:.6g} .. "
                 f"{w['volume_bounds'][1]:.6g}), {w['leaves']:,} leaves",
                 f"  type-2 singular leaves {w['type2_singular_leaves']:,}, type-1 singular leaves "
                 f"{w['type1_singular_leaves']:,}, undecided at full depth {w['undecided_leaves']:,}",
                 f"joint space Q: volume {q['volume']:.6g} of the joint box {q['box_volume']:.6g} "
                 f"({100 * q['volume'] / q['box_volume']:.1f} %), {q['leaves']:,} leaves"]
        by_count: dict[int, list[float]] = {}
        for c in q["components"]:
            by_count.setdefault(c["solutions"], []).append(c["volume"])
        lines.append(f"  Q - g(S): {len(q['components'])} components; by number of DKM solutions: "
                     + ", ".join(f"{k}: {len(v)} (volume {sum(v):.4g})" for k, v in sorted(by_count.items())))
        total = ws.volume()
        lines.append(f"aspects: {len(self.aspects.aspects)}")
        for a in self.aspects.aspects:
            lines.append(f"  WA{a.id + 1}: det A {'>' if a.sign > 0 else '<'} 0, volume {a.volume:.6g} "
                         f"({100 * a.volume / total:.1f} % of W), {a.leaves:,} leaves")
        if self.aspects.specks:
            lines.append(f"specks (components below {100 * o.speck_fraction:g} % of W, kept apart): "
                         f"{len(self.aspects.specks)}, total volume {sum(a.volume for a in self.aspects.specks):.3g}")
        d = self.domains
        lines.append(f"characteristic surfaces: {s['characteristic_leaves']:,} leaves")
        per_aspect = [sum(1 for r in d.regions if r.aspect == a.id) for a in self.aspects.aspects]
        lines.append(f"basic regions: {len(d.regions)} ({' + '.join(map(str, per_aspect))} by aspect), "
                     f"plus {len(d.slivers)} slivers below {100 * o.region_fraction:g} % of their aspect "
                     f"(volume {sum(r.volume for r in d.slivers):.3g}); {d.merged_fragments} fragments pinched by S_c merged, "
                     f"{d.split_regions} regions split (two solutions in one)")
        by_sol: dict[int, int] = {}
        for jd in d.joint_domains:
            by_sol[jd.solutions] = by_sol.get(jd.solutions, 0) + 1
        lines.append(f"joint-space domains: {len(d.joint_domains)}; by number of solutions: "
                     + ", ".join(f"{k}: {v}" for k, v in sorted(by_sol.items())))
        for jd in d.joint_domains:
            mark = "" if jd.solutions == jd.dkm_solutions else f" (solve_dkm counts {jd.dkm_solutions})"
            lines.append(f"  D{jd.id}: {jd.solutions} solutions ({' + '.join(map(str, jd.solutions_per_aspect))}"
                         f" by aspect), volume {jd.volume:.4g}{mark}")
        for a in self.aspects.aspects:
            groups = [u for u in d.uniqueness_domains if u.aspect == a.id]
            lines.append(f"uniqueness domains in WA{a.id + 1}: {len(groups)} (lower bound {d.lower_bound[a.id]}, "
                         f"{'met' if len(groups) == d.lower_bound[a.id] else 'not met'}; "
                         f"{'exact minimum' if d.exact[a.id] else 'heuristic: the greedy fallback'})")
        lines.append(f"uniqueness domains: {len(d.uniqueness_domains)}")
        c = self.checks
        lines.append(f"checks on {c['samples']} joint vectors {c['margin_cells']} joint cell(s) clear of g(S): "
                     + ", ".join(f"{k.replace('_', ' ')} {c[k]}" for k in
                                 ("count_mismatch", "wrong_domain", "two_in_one_region",
                                  "two_in_one_uniqueness_domain", "unresolved")))
        where = c.get("by_domain", {}).get("count_mismatch", {})
        if where:
            lines.append("  count mismatches by joint-space domain: "
                         + ", ".join(f"D{d}: {n}" for d, n in sorted(where.items(), key=lambda kv: int(kv[0]))))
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
        meta = {"format": FORMAT_VERSION, "robot": self.robot.name, "robot_fingerprint": self.robot.fingerprint(),
                "options": asdict(self.options), **self.aspects.to_json(), "domains": self.domains.to_json(),
                "checks": self.checks, "timings": self.timings}
        atomic_write_json(folder / "analysis.json", meta)

    @classmethod
    def load(cls, folder: str | Path, robot: Robot | None = None) -> "Analysis":
        """Load a saved analysis; ``robot`` defaults to the shipped robot of the saved name.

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
        robot = load_robot(meta["robot"]) if robot is None else robot
        if robot.fingerprint() != meta["robot_fingerprint"]:
            raise InputError(f"{folder}: saved for another robot (or geometry) than {robot.name!r}; "
                             "pass the robot it was computed for")
        with data:
            return cls(robot=robot, options=Options(**meta["options"]), workspace=Workspace.from_arrays(data),
                       aspects=Aspects.from_saved(data, meta), joint_space=JointSpace.from_arrays(data),
                       image_domain=np.asarray(data["image_domain"]), domains=Domains.from_saved(data, meta["domains"]),
                       checks=meta["checks"], timings=meta.get("timings", {}))


def _aspect_json(a: Aspect) -> dict:
    return {"id": a.id, "sign": a.sign, "volume": _r(a.volume), "leaves": a.leaves}


def _domains_json(d: Domains) -> dict:
    """The regions and domains in the summary (volumes rounded)."""
    return {
        "basic_regions": [{"id": r.id, "aspect": r.aspect, "volume": _r(r.volume), "domain": r.domain,
                           "leaves": r.leaves} for r in d.regions],
        "joint_space_domains": [{"id": j.id, "solutions": j.solutions,
                                 "solutions_per_aspect": list(j.solutions_per_aspect),
                                 "dkm_solutions": j.dkm_solutions, "volume": _r(j.volume),
                                 "regions": list(j.regions)} for j in d.joint_domains],
        "uniqueness_domains": [{"id": u.id, "aspect": u.aspect, "regions": list(u.regions),
                                "volume": _r(u.volume)} for u in d.uniqueness_domains],
        "sliver_regions": len(d.slivers),
        "merged_fragments": d.merged_fragments,
        "split_regions": d.split_regions,
        "uniqueness_lower_bound": list(d.lower_bound),
        "uniqueness_exact": list(d.exact),
    }
