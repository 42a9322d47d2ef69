"""The `analyser` command line.

    analyser robots                                   list the shipped robots
    analyser dkm ROBOT --q 14.98 15.38 12.0           all direct-kinematic solutions
    analyser dkm ROBOT --q-file FILE [--json]         one joint vector per line
    analyser analyse ROBOT [--depth D] [--out DIR]    the whole analysis
    analyser path ROBOT --q Q... --from I --to J      an assembly-mode changing trajectory
    analyser cusps ROBOT --section rho1=14.98         cusp points of g(S) in a section
    analyser sweep ROBOT --param b1b2=15:20:11 --out DIR   a design study over a grid of geometries
    analyser report DIR                               the HTML page of an analysis or a sweep folder

Errors in the input (a malformed robot file, a wrong number of joints, NaN) print one
line on stderr and exit with code 2.
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
from pathlib import Path

import numpy as np

from ..analysis import analyse
from ..cusps import cusp_points, section_curve
from ..model.errors import AnalyserError, InputError
from ..model.loader import list_robots, load_robot, robot_file, robot_summary
from ..numerics.cache import atomic_write_json, atomic_write_text, cache_dir
from ..numerics.dkm import solve_dkm
from ..numerics.kinematics import compile_robot, wrap_pose
from ..options import with_options
from ..paths import find_path
from ..result import FORMAT_VERSION, Analysis
from ..study import sweep
from .export import write_graphs, write_vtu

__all__ = ["main"]


def _geometry(pairs: list[str]) -> dict:
    out = {}
    for item in pairs or []:
        key, sep, value = item.partition("=")
        if not sep or not key.isidentifier():
            raise InputError(f"--param takes NAME=VALUE, got {item!r}")
        try:
            out[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            out[key] = value
    return out


def read_q_file(path: str, n: int) -> np.ndarray:
    """Joint vectors from a text file: one per line, numbers separated by spaces or commas, # comments."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise InputError(f"--q-file {path}: {exc.strerror}") from None
    rows = []
    for lineno, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].replace(",", " ").strip()
        if not line:
            continue
        try:
            row = [float(v) for v in line.split()]
        except ValueError:
            raise InputError(f"{path}:{lineno}: not a list of numbers: {line!r}") from None
        if len(row) != n:
            raise InputError(f"{path}:{lineno}: {len(row)} values, the robot has {n} joints")
        if not np.isfinite(row).all():
            raise InputError(f"{path}:{lineno}: NaN or infinite value")
        rows.append(row)
    if not rows:
        raise InputError(f"--q-file {path}: no joint vectors in the file")
    return np.array(rows)


def _cmd_robots(args) -> int:
    robots = list_robots()
    width = max(len(name) for name in robots)
    for name, path in robots.items():
        robot = load_robot(path)
        print(f"{name:<{width}}  {robot.n} DOF  pose ({', '.join(s.name for s in robot.pose)})  "
              f"joints ({', '.join(s.name for s in robot.joints)})  {robot_summary(path)}")
    return 0


def _cmd_dkm(args) -> int:

    robot = load_robot(args.robot, **_geometry(args.param))
    if args.q is not None:
        if len(args.q) != robot.n:
            raise InputError(f"--q has {len(args.q)} values, robot {robot.name!r} has {robot.n} joints "
                             f"({', '.join(s.name for s in robot.joints)})")
        q = np.array([args.q])
    else:
        q = read_q_file(args.q_file, robot.n)
    kin = compile_robot(robot)
    results = list(solve_dkm(kin, q))
    if args.plot:
        from .drawing import draw_assembly_modes
        if len(results) != 1:
            raise InputError("--plot draws the assembly modes of one joint vector: give --q, not --q-file")
        draw_assembly_modes(robot, results[0], args.plot)
    if args.json:
        json.dump([r.to_json() for r in results], sys.stdout, indent=1)
        print()
        return 0
    names = [s.name for s in robot.pose]
    for r in results:
        print(f"q = ({', '.join(f'{v:.10g}' for v in r.q)}): {len(r)} real solutions"
              + (f"  [{', '.join(r.flags)}]" if r.flags else ""))
        if len(r):
            print("  #  " + "".join(f"{nm:>12}" for nm in names) + "  det A   residual  status")
        for i, (X, d, res, st) in enumerate(zip(r.poses, r.det_A, r.residual, r.status), 1):
            print(f"  {i:<2} " + "".join(f"{v:12.6f}" for v in X)
                  + f"  {'+' if d > 0 else '-':>5}  {res:9.1e}  {st}")
    return 0


def _assignments(items: list[str] | None, what: str) -> dict[str, float]:
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        try:
            out[key] = float(value)
        except ValueError:
            raise InputError(f"{what} takes SYMBOL=NUMBER, got {item!r}") from None
        if not sep or not key:
            raise InputError(f"{what} takes SYMBOL=NUMBER, got {item!r}")
    return out


def _analysis(robot, args):
    """The analysis the options ask for: from the cache (keyed by robot, options and format), or computed."""

    options = with_options(args.preset, depth=args.depth, joint_depth=args.joint_depth, seed=args.seed,
                           dkm_seed=args.dkm_seed)
    cached = cache_dir() / "analysis" / f"{robot.name}-{robot.fingerprint()}-{options.key()}-v{FORMAT_VERSION}"
    if not args.no_cache and (cached / "analysis.json").exists():
        try:
            return Analysis.load(cached, robot)
        except (InputError, KeyError, ValueError):
            pass  # an unreadable cache entry is recomputed
    result = analyse(robot, options)
    result.save(cached)
    return result


def _solution_index(kin, q, index, pose, flag) -> int:
    """The 1-based DKM solution index given directly, or the solution nearest to a given pose."""
    if pose is None:
        if index is None:
            raise InputError(f"give {flag.replace('-pose', '')} INDEX or {flag} POSE")
        return index
    robot = kin.robot
    if len(pose) != robot.n:
        raise InputError(f"{flag} has {len(pose)} values, the pose has {robot.n} ({', '.join(s.name for s in robot.pose)})")
    sols = solve_dkm(kin, q)
    if len(sols) == 0:
        raise InputError(f"the joint vector has no real DKM solution (it lies outside Q)")
    d = wrap_pose(robot, sols.poses - np.asarray(pose))
    return int(np.argmin(np.abs(d).max(axis=1))) + 1


def _cmd_path(args) -> int:

    robot = load_robot(args.robot, **_geometry(args.param))
    if len(args.q) != robot.n:
        raise InputError(f"--q has {len(args.q)} values, robot {robot.name!r} has {robot.n} joints")
    kin = compile_robot(robot)
    start, goal = (_solution_index(kin, args.q, idx, pose, flag)
                   for idx, pose, flag in ((args.from_, args.from_pose, "--from-pose"),
                                           (args.to, args.to_pose, "--to-pose")))
    result = _analysis(robot, args)
    path = find_path(result, kin, args.q, start, goal, margin=args.margin)
    args.from_, args.to = start, goal
    counts = {d.id: d.solutions for d in result.domains.joint_domains}
    data = path.to_json()
    data["domain_solutions"] = [counts.get(d) for d in path.domains]
    if args.plot and path.found:
        from .plot import path_figure
        path_figure(result, path, args.plot)
        if robot.drawing is not None:  # and the manipulator along the path
            from .drawing import draw_frames
            frames = Path(args.plot).with_name(Path(args.plot).stem + "_frames.png")
            sign = int(np.sign(compile_robot(robot).det_A(path.start)))
            draw_frames(robot, path.poses, sign, frames)
    if args.json:
        json.dump(data, sys.stdout, indent=1)
        print()
    elif path.found:
        print(f"path from solution {args.from_} to {args.to}: {len(path.waypoints)} waypoints, "
              f"smallest |det A| {path.min_abs_det_A:.4g}, joints within "
              f"[{', '.join(f'{v:.3f}' for v in path.q_min)}] .. [{', '.join(f'{v:.3f}' for v in path.q_max)}]")
        print("joint-space domains crossed: " + " -> ".join(f"D{d} ({counts.get(d, '?')} solutions)"
                                                           for d in path.domains))
        print("checked densely (det A of one sign, joint limits) and by continuation: arrives at the goal")
    else:
        print(f"no path from solution {args.from_} to {args.to}: {path.reason}")
    return 0 if path.found else 1


def _cmd_cusps(args) -> int:

    robot = load_robot(args.robot, **_geometry(args.param))
    section = _assignments(args.section, "--section")
    result = _analysis(robot, args)
    kin = compile_robot(robot)
    cusps = cusp_points(result, kin, section)
    if args.csv:
        atomic_write_text(Path(args.csv), cusps.to_csv([s.name for s in robot.pose], [s.name for s in robot.joints]))
    if args.plot:
        from .plot import cusp_figure
        _, curve_q = section_curve(result, kin, section)
        cusp_figure(result, curve_q, cusps, args.plot)
    if args.json:
        json.dump(cusps.to_json(), sys.stdout, indent=1)
        print()
        return 0
    print(f"{len(cusps.poses)} cusp points of g(S) in the section "
          + ", ".join(f"{k} = {v:g}" for k, v in cusps.section.items()))
    names = [s.name for s in robot.joints] + [s.name for s in robot.pose]
    print("  #  " + "".join(f"{nm:>11}" for nm in names) + "   residual")
    for i, (X, q, r) in enumerate(zip(cusps.poses, cusps.q, cusps.residual), 1):
        print(f"  {i:<2} " + "".join(f"{v:11.5f}" for v in [*q, *X]) + f"   {r:.1e}")
    return 0


def _cmd_analyse(args) -> int:

    robot = load_robot(args.robot, **_geometry(args.param))
    result = _analysis(robot, args)
    out = Path(args.out or Path("out") / robot.name)
    out.mkdir(parents=True, exist_ok=True)
    result.save(out)
    atomic_write_json(out / "summary.json", result.summary())
    text = result.summary_text()
    atomic_write_text(out / "summary.txt", text + "\n")
    print(text)
    if not args.no_figures:
        from .plot import figures
        paths = figures(result, out / "figures", _assignments(args.w_section, "--w-section"),
                        _assignments(args.q_section, "--q-section"))
        print(f"figures: {', '.join(str(p) for p in paths)}")
    graphs = write_graphs(result.domains, out)
    print(f"graphs: {', '.join(str(p) for p in graphs)}")
    if args.vtu:
        write_vtu(result.workspace.tree, out / "workspace.vtu", cls=result.workspace.cls,
                  aspect=result.aspects.label.astype("int32"), region=result.domains.region.astype("int32"),
                  uniqueness_domain=result.domains.uniqueness_domain.astype("int32"))
        write_vtu(result.joint_space.tree, out / "joint_space.vtu", domain=result.joint_space.domain)
    atomic_write_json(out / "robot.json", {"robot_file": str(robot_file(args.robot)), "params": _geometry(args.param)})
    if args.report:
        from .report import write_report
        print(f"report: {write_report(result, out / 'report.html', out)}")
    print(f"written to {out}/ (summary.json, summary.txt, analysis.npz, analysis.json, robot.json, graphs"
          f"{', figures/' if not args.no_figures else ''}{', *.vtu' if args.vtu else ''}"
          f"{', report.html' if args.report else ''})")
    return 0


def _cmd_sweep(args) -> int:
    options = with_options(args.preset, depth=args.depth, joint_depth=args.joint_depth, seed=args.seed,
                           dkm_seed=args.dkm_seed)
    if not args.param:
        raise InputError("sweep: give at least one --param NAME=LO:HI:COUNT or NAME=V1,V2,...")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    out = Path(args.out or Path("out") / f"sweep-{Path(args.robot).stem}")
    table = sweep(args.robot, args.param, out, options, workers=args.workers, scheduler=args.scheduler,
                  time_budget=args.time_budget,
                  memory_budget=args.memory_budget * 2**30 if args.memory_budget else None,
                  retry_failed=args.retry_failed, report=not args.no_report, progress=True)
    print(table.without("reason").to_csv(), end="")
    for r in table.failed:
        print(f"failed: {r['design']}: {r['reason']}")
    print(f"written to {out}/ (table.csv, table.json, designs/"
          f"{', figures/, report.html' if not args.no_report and len(table) else ''})")
    return 0


def _cmd_report(args) -> int:
    folder = Path(args.dir)
    if not folder.is_dir():
        raise InputError(f"report: {folder}: no such folder")
    if (folder / "sweep.json").exists():
        from .report_sweep import write_sweep_report
        print(write_sweep_report(folder))
        return 0
    from .report import load_for_report, write_report
    print(write_report(load_for_report(folder), folder / "report.html", folder))
    return 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="analyser", description="Uniqueness domains of parallel manipulators.")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("robots", help="list the shipped robots").set_defaults(run=_cmd_robots)
    d = sub.add_parser("dkm", help="all real direct-kinematic solutions of joint vectors")
    d.add_argument("robot", help="a shipped robot's name or the path of a robot file")
    src = d.add_mutually_exclusive_group(required=True)
    src.add_argument("--q", type=float, nargs="+", metavar="Q", help="one joint vector")
    src.add_argument("--q-file", metavar="FILE", help="joint vectors, one per line")
    d.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="a geometry argument of the robot file's make(), e.g. mirrored=True")
    d.add_argument("--json", action="store_true", help="print JSON on stdout")
    d.add_argument("--plot", metavar="FILE", help="draw every assembly mode (PNG)")
    d.set_defaults(run=_cmd_dkm)
    a = sub.add_parser("analyse", help="the whole analysis: W, Q, singular sets, aspects, characteristic "
                                       "surfaces, basic regions, joint-space and uniqueness domains")
    a.add_argument("robot", help="a shipped robot's name or the path of a robot file")
    a.add_argument("--preset", default="default", help="fast, default or fine")
    a.add_argument("--depth", type=int, help="workspace tree depth (2^depth cells per axis)")
    a.add_argument("--joint-depth", type=int, help="joint-space grid depth (default: --depth + 1)")
    a.add_argument("--seed", type=int, help="seed of the sampled joint vectors (default 0)")
    a.add_argument("--dkm-seed", type=int, help="seed of the monodromy loops of the DKM start system")
    a.add_argument("--out", metavar="DIR", help="output folder (default out/ROBOT)")
    a.add_argument("--param", action="append", metavar="NAME=VALUE", help="a geometry argument of make()")
    a.add_argument("--w-section", action="append", metavar="SYMBOL=VALUE",
                   help="the pose section plane of the figures, e.g. phi=0.5")
    a.add_argument("--q-section", action="append", metavar="SYMBOL=VALUE",
                   help="the joint section plane of the figures, e.g. rho1=14.98")
    a.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    a.add_argument("--vtu", action="store_true", help="also export the trees as VTU for ParaView")
    a.add_argument("--no-cache", action="store_true", help="recompute even if a cached result exists")
    a.add_argument("--report", action="store_true", help="also write report.html, one self-contained page")
    a.set_defaults(run=_cmd_analyse)
    sw = sub.add_parser("sweep", help="a design study: analyse a grid of geometries, each in its own process")
    sw.add_argument("robot", help="a shipped robot's name or the path of a robot file")
    sw.add_argument("--param", action="append", metavar="NAME=LO:HI:COUNT|V1,V2",
                    help="a geometry argument of make() and its values (repeat for a grid)")
    sw.add_argument("--out", metavar="DIR", help="the sweep's folder (default out/sweep-ROBOT); a rerun resumes it")
    sw.add_argument("--workers", type=int, help="processes of the local pool (default: the cores)")
    sw.add_argument("--scheduler", metavar="ADDRESS", help="run on a dask.distributed cluster instead")
    sw.add_argument("--time-budget", type=float, metavar="SECONDS", help="per design; over it, the design fails")
    sw.add_argument("--memory-budget", type=float, metavar="GIB", help="per design; over it, the design fails")
    sw.add_argument("--retry-failed", action="store_true", help="analyse again the designs that failed")
    sw.add_argument("--no-report", action="store_true", help="skip the pages and figures")
    _analysis_flags(sw, geometry=False)
    sw.set_defaults(run=_cmd_sweep)
    rp = sub.add_parser("report", help="one self-contained HTML page for an analysis folder or a sweep folder")
    rp.add_argument("dir", metavar="DIR", help="a folder written by analyse --out or by sweep")
    rp.set_defaults(run=_cmd_report)
    pa = sub.add_parser("path", help="a non-singular trajectory between two DKM solutions of one aspect")
    pa.add_argument("robot")
    pa.add_argument("--q", type=float, nargs="+", required=True, metavar="Q", help="the joint vector")
    pa.add_argument("--from", dest="from_", type=int, help="solution index, as analyser dkm lists")
    pa.add_argument("--to", type=int, help="solution index, as analyser dkm lists")
    pa.add_argument("--from-pose", type=float, nargs="+", metavar="X", help="or the pose nearest the start")
    pa.add_argument("--to-pose", type=float, nargs="+", metavar="X", help="or the pose nearest the goal")
    pa.add_argument("--margin", type=float, default=0.0, help="distance kept from the joint limits")
    pa.add_argument("--json", action="store_true", help="print JSON on stdout")
    pa.add_argument("--plot", metavar="FILE", help="a figure of the path in W and of q(t) in Q (PNG)")
    _analysis_flags(pa)
    pa.set_defaults(run=_cmd_path)
    cu = sub.add_parser("cusps", help="cusp points of the image of the singular surface in a joint section")
    cu.add_argument("robot")
    cu.add_argument("--section", action="append", required=True, metavar="JOINT=VALUE",
                    help="the fixed joints of the 2-D section, e.g. rho1=14.98")
    cu.add_argument("--json", action="store_true", help="print JSON on stdout")
    cu.add_argument("--csv", metavar="FILE", help="write the cusps as CSV")
    cu.add_argument("--plot", metavar="FILE", help="the section with g(S) and its cusps (PNG)")
    _analysis_flags(cu)
    cu.set_defaults(run=_cmd_cusps)
    return p


def _analysis_flags(parser, geometry: bool = True) -> None:
    """The options that choose the analysis a command works on (as for analyse); with
    ``geometry``, also --param and --no-cache."""
    flags = [("--preset", dict(default="default")), ("--depth", dict(type=int)), ("--joint-depth", dict(type=int)),
             ("--seed", dict(type=int)), ("--dkm-seed", dict(type=int))]
    if geometry:
        flags += [("--param", dict(action="append")), ("--no-cache", dict(action="store_true"))]
    for flag, kw in flags:
        parser.add_argument(flag, **kw, help="as for analyse")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return args.run(args)
    except AnalyserError as exc:
        print(f"analyser: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("analyser: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
