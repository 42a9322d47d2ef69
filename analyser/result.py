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

from .aspects import Aspect, Aspects
from .cache import atomic_write_json, save_npz_atomic
from .domains import BasicRegion, Domains, JointDomain, UniquenessDomain
from .errors import InputError
from .jointspace import JointSpace
from .robot import Robot
from .workspace import CLASS_NAMES, Workspace

__all__ = ["Analysis", "FORMAT_VERSION"]

FORMAT_VERSION = 2


def _r(v: float) -> float:
    """Volumes rounded to 10 significant digits: the summary reads the same on every machine."""
    return float(f"{v:.10g}")


@dataclass(frozen=True, eq=False)
class Analysis:
    """Everything `analyse` computed for one robot and one set of options."""
    robot: Robot
    options: "object"
    workspace: Workspace
    aspects: Aspects
    joint_space: JointSpace
    component: np.ndarray
    domains: Domains
    checks: dict
    timings: dict = field(default_factory=dict)

    # --- summaries ------------------------------------------------------------------------
    def summary(self) -> dict:
        """The summary as a JSON-ready dict (``summary.json``)."""
        ws, js = self.workspace, self.joint_space
        lo, hi = ws.volume_bounds()
        comp_vol = np.bincount(np.maximum(js.component, 0), weights=js.tree.volumes() * (js.component >= 0),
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
            "characteristic_leaves": int(((self.component == -1) & (self.aspects.label >= 0)).sum()),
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
                 f"options: depth {o.depth} ({1 << o.depth} cells per axis) + {o.extra} around S_c, "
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
            groups = [u for u in d.uniqueness if u.aspect == a.id]
            lines.append(f"uniqueness domains in WA{a.id + 1}: {len(groups)} (lower bound {d.lower_bound[a.id]}, "
                         f"{'met' if len(groups) == d.lower_bound[a.id] else 'not met'}; "
                         f"{'exact minimum' if d.exact[a.id] else 'heuristic'})")
        lines.append(f"uniqueness domains: {len(d.uniqueness)}")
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
        """Write ``analysis.npz`` and ``analysis.json`` into ``folder`` (atomically)."""
        folder = Path(folder)
        d = self.domains
        arrays = {**self.workspace.arrays(), **self.joint_space.arrays(), "aspect_label": self.aspects.label,
                  "component": self.component, "region": d.region, "territory": d.territory, "unique": d.unique}
        save_npz_atomic(folder / "analysis.npz", **arrays)
        meta = {"format": FORMAT_VERSION, "robot": self.robot.name, "robot_fingerprint": self.robot.fingerprint(),
                "options": asdict(self.options),
                "aspects": [_aspect_json(a) for a in self.aspects.aspects],
                "specks": [_aspect_json(a) for a in self.aspects.specks],
                "domains": _domains_json(d, full=True), "checks": self.checks, "timings": self.timings}
        atomic_write_json(folder / "analysis.json", meta)

    @classmethod
    def load(cls, folder: str | Path, robot: Robot | None = None) -> "Analysis":
        """Load a saved analysis; ``robot`` defaults to the shipped robot of the saved name.

        Raises
        ------
        InputError
            If the files are missing or were written by another robot than ``robot``.
        """
        from .analysis import Options
        from .loader import load_robot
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
            ws = Workspace.from_arrays(data)
            js = JointSpace.from_arrays(data)
            label = np.asarray(data["aspect_label"])
            arr = {k: np.asarray(data[k]) for k in ("component", "region", "territory", "unique")}
        dm = meta["domains"]
        domains = Domains(region=arr["region"], territory=arr["territory"], unique=arr["unique"],
                          regions=tuple(BasicRegion(**r) for r in dm["basic_regions"]),
                          slivers=tuple(BasicRegion(**r) for r in dm["slivers"]),
                          joint_domains=tuple(JointDomain(**{**j, "solutions_per_aspect": tuple(j["solutions_per_aspect"]),
                                                             "regions": tuple(j["regions"])})
                                              for j in dm["joint_space_domains"]),
                          adjacency=tuple(tuple(p) for p in dm["adjacency"]),
                          uniqueness=tuple(UniquenessDomain(**{**u, "regions": tuple(u["regions"])})
                                           for u in dm["uniqueness_domains"]),
                          exact=tuple(dm["exact"]), lower_bound=tuple(dm["lower_bound"]),
                          merged_fragments=dm["merged_fragments"], split_regions=dm["split_regions"])
        aspects = Aspects(label=label, aspects=tuple(Aspect(**a) for a in meta["aspects"]),
                          specks=tuple(Aspect(**a) for a in meta["specks"]))
        return cls(robot=robot, options=Options(**meta["options"]), workspace=ws, aspects=aspects,
                   joint_space=js, component=arr["component"], domains=domains, checks=meta["checks"],
                   timings=meta.get("timings", {}))


def _aspect_json(a: Aspect) -> dict:
    return {"id": a.id, "sign": a.sign, "volume": _r(a.volume), "leaves": a.leaves}


def _domains_json(d: Domains, full: bool = False) -> dict:
    """The regions and domains as JSON; ``full`` adds what reloading needs (as saved, unrounded)."""
    rnd = (lambda v: v) if full else _r
    out = {
        "basic_regions": [{"id": r.id, "aspect": r.aspect, "volume": rnd(r.volume), "domain": r.domain,
                           "leaves": r.leaves} for r in d.regions],
        "joint_space_domains": [{"id": j.id, "solutions": j.solutions,
                                 "solutions_per_aspect": list(j.solutions_per_aspect),
                                 "dkm_solutions": j.dkm_solutions, "volume": rnd(j.volume),
                                 "regions": list(j.regions)} for j in d.joint_domains],
        "uniqueness_domains": [{"id": u.id, "aspect": u.aspect, "regions": list(u.regions),
                                "volume": rnd(u.volume)} for u in d.uniqueness],
    }
    extra = {"slivers": [{"id": r.id, "aspect": r.aspect, "volume": rnd(r.volume), "domain": r.domain,
                          "leaves": r.leaves} for r in d.slivers],
             "adjacency": [list(p) for p in d.adjacency], "exact": list(d.exact),
             "lower_bound": list(d.lower_bound), "merged_fragments": d.merged_fragments,
             "split_regions": d.split_regions}
    if full:
        out.update(extra)
    else:
        out["sliver_regions"] = len(d.slivers)
        out["merged_fragments"] = d.merged_fragments
        out["split_regions"] = d.split_regions
        out["uniqueness_lower_bound"] = list(d.lower_bound)
        out["uniqueness_exact"] = list(d.exact)
    return out
