"""The commands of the `analyser` command line: each takes the parsed arguments and returns the
exit code (`analyser.io.cli` parses and dispatches)."""

from __future__ import annotations

import json
import math
import sys
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ..analysis import analyse
from ..cusps import check_section, cusp_points, section_curve
from ..model.errors import InputError, counted
from ..model.loader import list_robots, load_robot, robot_doc, robot_file, robot_summary
from ..numerics.cache import atomic_copy, atomic_write_json, atomic_write_text, cache_dir, source_version
from ..numerics.dkm import solve_dkm
from ..numerics.homotopy import DEFAULT_START_SEED
from ..numerics.kinematics import compile_robot, wrap_pose
from ..options import with_options
from ..paths import check_solution_indices, check_within_limits, find_path
from ..result import FORMAT_VERSION, ROBOT_FILE, Analysis
from ..study import sweep
from ..study.table import design_row
from .arguments import assignments, default_folder, finite, geometry, read_q_file, writable_file, writable_folder
from .dkmout import save_npz, write_csv, write_json
from .export import write_graphs, write_vtu
from .sections import check_sections

__all__ = ["cmd_robots", "cmd_dkm", "cmd_analyse", "cmd_path", "cmd_cusps", "cmd_sweep", "cmd_report"]


def cmd_robots(args) -> int:
    if args.name:
        doc, geometry, make_doc = robot_doc(args.name)
        robot = load_robot(args.name)
        print(doc)
        print(f"\ngeometry: make({', '.join(f'{k}={v!r}' for k, v in geometry)})")
        if make_doc:
            print("  " + make_doc.replace("\n", "\n  "))
        print(f"\n{robot.n} DOF; pose ({', '.join(s.name for s in robot.pose)}); joints "
              f"({', '.join(s.name + (' periodic' if p else '') for s, p in zip(robot.joints, robot.joint_periods))}); "
              f"working modes: {len(robot.modes)}")
        return 0
    robots = list_robots()
    width = max(len(name) for name in robots)
    for name, path in robots.items():
        robot = load_robot(path)
        modes = f"{len(robot.modes)} mode{'s' if len(robot.modes) > 1 else ''}"
        print(f"{name:<{width}}  {robot.n} DOF  {modes:<8} pose ({', '.join(s.name for s in robot.pose)})  "
              f"joints ({', '.join(s.name for s in robot.joints)})  {robot_summary(path)}")
    return 0


def cmd_dkm(args) -> int:
    robot = load_robot(args.robot, **geometry(args))
    if args.q is not None:
        if len(args.q) != robot.n:
            raise InputError(f"--q has {len(args.q)} values, robot {robot.name!r} has {robot.n} joints "
                             f"({', '.join(s.name for s in robot.joints)})")
        q = np.array([args.q])
        finite(args.q, "--q")
    else:
        q = read_q_file(args.q_file, robot.n)
    if args.plot and len(q) != 1:
        raise InputError("--plot draws the assembly modes of one joint vector: give --q, not --q-file")
    args.plot = writable_file(args.plot, "--plot", ".png")
    args.npz = writable_file(args.npz, "--npz", ".npz")
    kin = compile_robot(robot)
    seed = DEFAULT_START_SEED if args.dkm_seed is None else args.dkm_seed
    batch = solve_dkm(kin, q, seed=seed, certify=args.certify)
    start = kin.start_system(seed).start_system
    if args.plot:
        from .drawing import draw_assembly_modes
        draw_assembly_modes(robot, batch[0], args.plot)
        print(f"figure: {args.plot}", file=sys.stderr)
    if args.npz:
        save_npz(batch, args.npz)
    if args.csv:
        write_csv(batch, sys.stdout, [s.name for s in robot.joints], [s.name for s in robot.pose])
    elif args.json:
        if args.certify:  # the certified count rests on the start system: say how it was found
            sys.stdout.write('{"start_system": ' + json.dumps(start.record()) + ',\n"results": ')
            write_json(batch, sys.stdout)
            sys.stdout.write("}\n")
        else:
            write_json(batch, sys.stdout)
    elif not args.npz:
        modes = kin.modes_of(batch.q[batch.owner], batch.poses) if len(robot.modes) > 1 and len(batch.poses) else None
        _print_dkm(robot, batch, start if args.certify else None, modes)
    return 0


def _print_dkm(robot, batch, start, modes=None) -> None:
    """The solutions as a table per joint vector; with certification, the root count first."""
    if start is not None:
        bounds = f"Bezout number {start.bezout}" + (f", mixed volume {start.mixed_volume}"
                                                     if start.mixed_volume is not None else "")
        print(f"root count {start.root_count} ("
              + (f"certified by the trace test, residual {start.trace_residual:.1e}" if start.certified
                 else "NOT certified: " + (start.reason or "the trace test failed"))
              + f"; {bounds}; seed {start.seed})")
    names = [s.name for s in robot.pose]
    for k, r in enumerate(batch):
        count = "" if r.count_certified is None else ("  (count certified)" if r.count_certified
                                                      else f"  (count not certified: {r.why})")
        print(f"q = ({', '.join(f'{v:.10g}' for v in r.q)}): {len(r)} real solutions{count}"
              + (f"  [{', '.join(r.flags)}]" if r.flags else ""))
        if len(r):
            print("  #  " + "".join(f"{nm:>12}" for nm in names) + "  det A   residual  status"
                  + ("         certified" if r.certified is not None else "")
                  + ("  working modes" if modes is not None else ""))
        cert = r.certified if r.certified is not None else [None] * len(r)
        first = int(batch.offsets[k])
        for i, (X, d, res, st, c) in enumerate(zip(r.poses, r.det_A, r.residual, r.status, cert), 1):
            print(f"  {i:<2} " + "".join(f"{v:12.6f}" for v in X)
                  + f"  {'+' if d > 0 else '-':>5}  {res:9.1e}  {st}"
                  + ("" if c is None else f"{'':>{22 - len(st)}}{'yes' if c else 'no'}")
                  + ("" if modes is None else
                     f"  {' '.join(str(m) for m in np.flatnonzero(modes[first + i - 1])) or 'none'}"))


_SAVER = ThreadPoolExecutor(1)   # writes analyses into the cache


def _analysis(robot, args):
    """The analysis the options ask for: from the cache (keyed by robot, options, format and the
    code of analyser itself), or computed and saved there."""
    result, saving = _cached_analysis(robot, args)
    saving.result()
    return result


def _options(args):
    return with_options(args.preset, depth=args.depth, joint_depth=args.joint_depth, seed=args.seed,
                        dkm_seed=args.dkm_seed)


def _cached_analysis(robot, args) -> tuple[Analysis, Future]:
    """`_analysis`, with the cache written in a thread while the caller goes on (its deflate runs
    outside the GIL, beside the figures); the future gives the cache folder once written."""
    options = _options(args)
    cached = cache_dir() / "analysis" / (f"{robot.name}-{robot.fingerprint()}-{options.key()}-v{FORMAT_VERSION}"
                                         f"-{source_version()}")
    if not args.no_cache and (cached / "analysis.json").exists():
        try:
            saved = Future()
            saved.set_result(cached)
            return Analysis.load(cached, robot), saved
        except (InputError, KeyError, ValueError):
            pass  # an unreadable cache entry is recomputed
    shown = getattr(args, "progress", False)
    result = analyse(robot, options, progress=("lines" if not sys.stderr.isatty() else True) if shown else None)
    return result, _SAVER.submit(lambda: result.save(cached) or cached)


def _solution_index(kin, sols, index, pose, flag) -> int:
    """The 1-based DKM solution index given directly, or the solution nearest to a given pose."""
    if pose is None:
        if index is None:
            raise InputError(f"give {flag.replace('-pose', '')} INDEX or {flag} POSE")
        return index
    robot = kin.robot
    if len(pose) != robot.n:
        raise InputError(f"{flag} has {len(pose)} values, the pose has {robot.n} ({', '.join(s.name for s in robot.pose)})")
    d = wrap_pose(robot, sols.poses - np.asarray(pose))
    return int(np.argmin(np.abs(d).max(axis=1))) + 1


def _solutions(k: int | None) -> str:
    return "? solutions" if k is None else counted(k, "solution")


def cmd_path(args) -> int:

    robot = load_robot(args.robot, **geometry(args))
    if len(args.q) != robot.n:
        raise InputError(f"--q has {len(args.q)} values, robot {robot.name!r} has {robot.n} joints")
    finite(args.q, "--q")
    for flag, pose in (("--from-pose", args.from_pose), ("--to-pose", args.to_pose)):
        if pose is not None:
            finite(pose, flag)
    if not (math.isfinite(args.margin) and args.margin >= 0):
        raise InputError(f"--margin {args.margin:g}: the distance kept from the joint limits must be a finite "
                         f"number >= 0")
    args.plot = writable_file(args.plot, "--plot", ".png")
    check_within_limits(robot, args.q)
    kin = compile_robot(robot)
    sols = solve_dkm(kin, args.q)
    check_solution_indices(args.q, len(sols))   # outside Q: said before the analysis, which takes a while
    start, goal = (_solution_index(kin, sols, idx, pose, flag)
                   for idx, pose, flag in ((args.from_, args.from_pose, "--from-pose"),
                                           (args.to, args.to_pose, "--to-pose")))
    check_solution_indices(args.q, len(sols), start, goal)
    result = _analysis(robot, args)
    path = find_path(result, kin, args.q, start, goal, margin=args.margin)
    args.from_, args.to = start, goal
    counts = {d.id: d.solutions for d in result.domains.joint_domains}
    data = path.to_json()
    data["domain_solutions"] = [counts.get(d) for d in path.domains]
    if args.plot and path.found:
        from .plot import path_figure
        path_figure(result, path, args.plot)
        print(f"figure: {args.plot}", file=sys.stderr)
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
        print("joint-space domains crossed: " + " -> ".join(f"D{d} ({_solutions(counts.get(d))})"
                                                           for d in path.domains))
        print("checked densely (det A of one sign, joint limits) and by continuation: arrives at the goal")
    else:
        print(f"no path from solution {args.from_} to {args.to}: {path.reason}")
    return 0 if path.found else 1


def cmd_cusps(args) -> int:

    robot = load_robot(args.robot, **geometry(args))
    section = assignments(args.section, "--section")  # none for a 2-DOF robot: the cusps of g(S) in Q
    check_section(robot, section, "--section")  # before the analysis, which takes a while
    args.csv = writable_file(args.csv, "--csv")
    args.plot = writable_file(args.plot, "--plot", ".png")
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
    where = ("the section " + ", ".join(f"{k} = {v:g}" for k, v in cusps.section.items()) if cusps.section
             else "Q (2 joints, no section)")
    print(f"{len(cusps.poses)} cusp points of g(S) in {where}")
    names = [s.name for s in robot.joints] + [s.name for s in robot.pose]
    print("  #  " + "".join(f"{nm:>11}" for nm in names) + "   residual")
    for i, (X, q, r) in enumerate(zip(cusps.poses, cusps.q, cusps.residual), 1):
        print(f"  {i:<2} " + "".join(f"{v:11.5f}" for v in [*q, *X]) + f"   {r:.1e}")
    return 0


def cmd_analyse(args) -> int:

    robot = load_robot(args.robot, **geometry(args))
    modes = range(len(robot.modes)) if args.mode is None else [_mode(robot, args.mode)]
    args.w_section = assignments(args.w_section, "--w-section")
    args.q_section = assignments(args.q_section, "--q-section")
    check_sections(robot, args.w_section, args.q_section)   # before the analysis, which takes a while
    _options(args)   # (a bad preset or depth: said before any mode's heading)
    # out/ROBOT as given: a robot file's stem (a user's copy of rpr2.py that keeps name="rpr2" does
    # not write over out/rpr2), a shipped robot's name; never over another file's analysis
    out = writable_folder(Path(args.out or default_folder(args.robot)), "--out")
    if args.no_figures and (args.w_section or args.q_section):
        print("analyser: --w-section and --q-section choose the figures' planes: no effect with --no-figures",
              file=sys.stderr)
    several = len(modes) > 1
    results, problems = [], 0
    for m in modes:
        r = robot.in_mode(m)
        if several:
            print(f"=== working {r.mode_name} ===")
        result, saving = _cached_analysis(r, args)
        summary = _write_analysis(result, out / f"mode_{m}" if several else out, args, saving)
        problems += len(summary["problems"])
        results.append((r, summary))   # the summary alone: a mode's trees go before the next's
        del result, saving
    if several:
        table = modes_table(results)
        atomic_write_text(out / "modes.txt", table + "\n")
        atomic_write_json(out / "modes.json", [{"mode": r.mode, "branches": list(r.modes[r.mode]),
                                                **design_row(summary)} for r, summary in results])
        print(table)
        print(f"the modes side by side: {out}/modes.txt, modes.json; each mode's outputs in {out}/mode_K/")
    if problems:   # the analysis contradicts itself: say so loudly, and exit with a code of its own
        print(f"analyser: the analysis reports {problems} problems (see 'consistency' above)", file=sys.stderr)
        return 3
    return 0


def _mode(robot, mode: int) -> int:
    if not 0 <= mode < len(robot.modes):
        raise InputError(f"--mode {mode}: robot {robot.name!r} has {len(robot.modes)} working modes "
                         f"(0..{len(robot.modes) - 1})")
    return mode


def modes_table(results) -> str:
    """The working modes side by side: W, aspects, domains by DKM count, regions, uniqueness domains;
    ``results`` holds (the robot in its mode, its analysis's summary) per mode."""
    head = f"{'mode':<24}{'vol W':>10}{'aspects':>9}  {'domains by DKM count':<28}{'regions':>8}{'UDs':>5}{'problems':>10}"
    lines = [head]
    for robot, summary in results:
        row = design_row(summary)
        counts = ", ".join(f"{k}: {v}" for k, v in sorted((int(c[8:-1]), v) for c, v in row.items()
                                                              if c.startswith("domains["))) or "-"
        lines.append(f"{robot.mode_name:<24}{row['W_volume']:>10.4g}{row['aspects']:>9}  {counts:<28}"
                     f"{row['basic_regions']:>8}{row['uniqueness_domains']:>5}{row['problems']:>10}")
    return "\n".join(lines)


def _write_analysis(result, out: Path, args, saving: Future) -> dict:
    """Write one analysis's outputs into ``out``, print its summary; returns the summary (summary.json).
    The analysis itself is copied from the cache folder that ``saving`` gives, once written."""
    robot = result.robot
    out.mkdir(parents=True, exist_ok=True)
    summary = result.summary()
    atomic_write_json(out / "summary.json", summary)
    text = result.summary_text()
    atomic_write_text(out / "summary.txt", text + "\n")
    print(text)
    if not args.no_figures:
        from .plot import figures
        paths = figures(result, out / "figures", args.w_section, args.q_section, fork=True)
        print(f"figures: {', '.join(str(p) for p in paths)}")
    graphs = write_graphs(result.domains, out)
    print(f"graphs: {', '.join(str(p) for p in graphs)}")
    if args.vtu:
        write_vtu(result.workspace.tree, out / "workspace.vtu", cls=result.workspace.cls,
                  aspect=result.aspects.label.astype("int32"), region=result.domains.region.astype("int32"),
                  uniqueness_domain=result.domains.uniqueness_domain.astype("int32"))
        q_tree, q_domain = result.joint_space.coarse_tree   # coarse cells; -1 where the band's fine cells lie
        write_vtu(q_tree, out / "joint_space.vtu", domain=q_domain.astype("int32"))
    atomic_write_json(out / ROBOT_FILE, {"robot_file": str(robot_file(args.robot)), "params": geometry(args),
                                           "mode": robot.mode})
    try:
        saved = saving.result()
    except OSError as e:   # the cache could not be written: the output folder still gets the analysis
        print(f"analyser: the cache could not be written ({e}); saving into {out} alone", file=sys.stderr)
        result.save(out)
    else:
        for name in ("analysis.npz", "analysis.json"):
            atomic_copy(saved / name, out / name)
    if args.report:
        from .report import write_report
        print(f"report: {write_report(result, out / 'report.html', out)}")
    print(f"written to {out}/ (summary.json, summary.txt, analysis.npz, analysis.json, robot.json, graphs"
          f"{', figures/' if not args.no_figures else ''}{', *.vtu' if args.vtu else ''}"
          f"{', report.html' if args.report else ''})")
    return summary


def cmd_sweep(args) -> int:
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


def cmd_report(args) -> int:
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
