"""`analyse(robot, options) -> Analysis`: the paper's method, step by step, in its order.

    2.2   the workspace tree W over the pose box (octree model)
    2.3   the type-1 and type-2 singular sets, as leaf sets of W
    3.1   the reachable joint space Q: the band covering g(S), and the joint-space domains
    4     the characteristic surfaces S_c, with W refined around them   } in a thread, beside
    3.1   the aspects: components of W minus the singular surface     } the Q side's 5.1
          (joined where a certified path in W - S runs between them, after 5.1's sheets)
    5.1   the DKM count of every domain, measured; necks where the band cut one domain in two,
          decided by certified paths; the sheets of solutions over each domain
          (Q side), their adjacency across g(S); the solutions placed in the aspects; the
          fragments of WA - S_c (W side): the basic regions and components
    5.2   the uniqueness domains
    5     sampled checks of Proposition 1 and Theorems 1 and 2

A robot whose IKM has branches is analysed per working mode (`analyse_modes`); each mode is
a robot of its own (`Robot.in_mode`) whose DKM counts keep the solutions its branches map
back onto q. This is the only module that sequences the steps. Each step takes values and returns
values, and is a function of its own module, callable alone from a research script
(`examples/steps.py` runs them one by one).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .io.progress import Progress
from .model.robot import Robot
from .numerics.ccompile import sharing_cores
from .numerics.kinematics import compile_robot
from .options import PRESETS, Options
from .result import Analysis
from .sets.aspects import find_aspects, join_aspects
from .sets.characteristic import characteristic_surfaces
from .sets.checks import check_domains
from .sets.crossings import cross_band
from .sets.domains import find_domains, kept_domains
from .sets.jointspace import build_domains
from .sets.necks import find_necks, join_domains
from .sets.raster_c import library as raster_library
from .sets.sampling import dkm_solutions, measure_domains, place_in_aspects
from .sets.sheets import carry_sheets, clean_cells, place_sheets, sheet_paths
from .sets.singular_image import mark_singular_image, singular_pieces
from .sets.volumes_c import library as volumes_library
from .sets.workspace import build_workspace

__all__ = ["analyse", "analyse_modes"]


def analyse(robot: Robot, options: Options | None = None, progress: bool | str | None = None) -> Analysis:
    """Run the analysis of ``robot`` (see the module docstring for the steps).

    Parameters
    ----------
    robot : from `load_robot`.
    options : an `Options`, or None for ``PRESETS["default"]``.
    progress : print progress on stderr (default: when stderr is a terminal); "lines": as plain
        lines for a log (`analyser.io.progress.Progress`).
    """
    o = PRESETS["default"] if options is None else options
    rng = np.random.default_rng(o.seed)
    log = Progress(progress)
    n = robot.n
    with log.step("compile"):
        kin = compile_robot(robot)
        _build(kin, o)
    with log.step("workspace"):
        ws = build_workspace(kin, o.depth, o.min_depth, o.mean_value, progress=log.levels("workspace"),
                             singular_depth=o.w_singular_depth())
    with log.step("joint space"):
        lo_q, hi_q = np.array(robot.joint_limits, dtype=float).T
        fine = o.q_depth(n)
        lo, hi = ws.tree.bounds(ws.may_meet_singular)
        cell = (hi_q - lo_q) / (1 << fine)
        remainder = o.band_remainder * cell
        pieces = singular_pieces(kin, lo, hi, remainder, mean_value=o.mean_value,
                                 edge_boxes=ws.tree.bounds(ws.boundary) if kin.edges else None,
                                 progress=log.pieces("joint space"), overhang=cell)
        band = mark_singular_image(pieces, lo_q, hi_q, fine)
        n_pieces = len(pieces)
        js = build_domains(band, lo_q, hi_q, fine, [p is not None for p in robot.joint_periods])
        del band, lo, hi   # the fine preset's band alone is 41 million cells
    # Sections 4 and 3.1 on the W side (S_c, then the aspects) run in a thread beside the DKM work
    # of section 5.1 on the Q side (counts, necks, sheets), which needs the aspects only to place
    # its solutions in them, at the end: on two cores the one's compiled loops fill the other's
    # Python and numpy stretches. The thread first builds the graph of clean cells that the
    # sheets are carried on (a neck's join only relabels it), which balances the two sides
    beside = ThreadPoolExecutor(1)
    try:
        clean = beside.submit(_beside, clean_cells, js)   # the sheets' graph first: a join only relabels it
        w_side = beside.submit(_beside, _w_side, kin, ws, js, o)
        with sharing_cores(), log.step("domain counts"):
            kept = kept_domains(js, o.speck_fraction / 2)   # below half the threshold of the box: specks
            counts = measure_domains(kin, js, kept, o.count_samples, rng, o.dkm_seed)
        with sharing_cores(), log.step("necks"):
            necks = find_necks(kin, pieces, js, counts, kept, remainder, np.random.default_rng([o.seed, 1]))
            js, counts = join_domains(js.with_counts(counts), counts, necks.lut)
            kept = np.unique(necks.lut[kept])
            del pieces
        with sharing_cores(), log.step("sheets"):
            seeds = lambda q: _solutions_per_point(kin, q, o.dkm_seed)
            nodes, node_domain = clean.result()
            sheets = carry_sheets(kin, js, seeds, kept, counts.counts, clean=(nodes, necks.relabel(node_domain)))
            sheets = cross_band(kin, js, sheets, o.crossings_per_pair, rng)
        with log.step("waiting for S_c and the aspects"):
            ws, image_domain, aspects, w_timings = w_side.result()
    except BaseException:   # an interrupt or an error here: return now; the thread's job ends on its own
        beside.shutdown(wait=False, cancel_futures=True)
        raise
    beside.shutdown()
    log.timings.update(w_timings)
    image_domain = necks.relabel(image_domain)   # S_c was found before the join
    with log.step("aspects joined across thin passages"):
        # a sheet of solutions over a domain lies in W - S: found in two aspects, it shows a passage
        # too thin for W's leaves, which certified segments along it decide
        sheets = place_sheets(sheets, _aspect_of(ws, aspects), np.random.default_rng([o.seed, 2]))
        points, edges = sheet_paths(sheets)
        aspects, joins = join_aspects(kin, ws, aspects, points, edges, o.speck_fraction, mean_value=o.mean_value)
    with log.step("solutions in the aspects"):
        aspect_of = _aspect_of(ws, aspects)
        counts = place_in_aspects(counts, aspect_of, len(aspects.aspects))
        js = js.with_counts(counts)
        sheets = place_sheets(sheets, aspect_of, np.random.default_rng([o.seed, 2]))
    with log.step("basic regions and domains"):
        domains = find_domains(kin, ws, aspects, image_domain, js, counts, sheets, o.speck_fraction)
    with log.step("checks"):
        checks = check_domains(kin, ws, js, domains, sheets, o.check_samples, rng, dkm_seed=o.dkm_seed)
    return Analysis(robot=robot, options=o, workspace=ws, aspects=aspects, joint_space=js,
                    image_domain=image_domain, domains=domains, sheets_summary={**sheets.summary(), "aspect_joins": joins},
                    checks=checks, timings=dict(log.timings), pieces=n_pieces, necks=necks.summary())


def analyse_modes(robot: Robot, options: Options | None = None, progress: bool | None = None) -> list[Analysis]:
    """`analyse` in every working mode of ``robot`` (Chablat and Wenger's working modes: W, its
    singular sets, aspects and domains per choice of IKM branch per joint), in mode order; one
    analysis for a robot with a single IKM."""
    return [analyse(robot.in_mode(m), options, progress) for m in range(len(robot.modes))]


def _aspect_of(ws, aspects):
    """The aspect of each pose (M, n) -> (M,), -1 in none."""
    return lambda X: aspects.of_leaves(ws.tree.locate(X))


def _beside(job, *args):
    """``job(*args)`` in the thread beside the Q side, sharing the cores with it."""
    with sharing_cores():
        return job(*args)


def _w_side(kin, ws, js, o: Options):
    """S_c with W refined around it, then the aspects, timed apart (run beside the Q side: quiet)."""
    log = Progress(False)
    with log.step("characteristic surfaces"):
        ws, image_domain = characteristic_surfaces(kin, ws, js, o.depth, o.sc_depth(), o.mean_value)
    with log.step("aspects"):
        aspects = find_aspects(ws, o.speck_fraction)
    return ws, image_domain, aspects, log.timings


def _build(kin, o: Options) -> None:
    """Build what the steps compile on first use, two jobs at a time: on a cold cache each waits
    on the C compiler for much of its time, so the symbolic work of one overlaps the other's.
    (Leaving the jobs the workspace does not need to run beside it gained nothing: measured.)
    The joint space's own functions (A of (X, q), g on each edge of its domain) are among them:
    built in that step, they took the 3-PRR's mode 0 at depth 5 from 9.5 to 4.1 s of it from
    a cold cache, on one core."""
    _ = kin.sign_test, kin.edges    # (symbolic, quick: once, before the threads that read them)
    jobs = [lambda: kin.start_system(o.dkm_seed), lambda: kin.enclosure(centred=o.mean_value),   # (W's cells)
            kin.g_jacobian_enclosure, raster_library, volumes_library]
    if o.mean_value and kin.conditions:
        jobs += [lambda: kin.lifted_f]   # (builds lifted_a)
    if kin.conditions and (o.mean_value or kin.edges):
        jobs += [lambda: kin.g_real]     # (where each edge may lie, and the cut in (X, q))
    for edge in kin.edges:
        jobs += [lambda e=edge: e.enclosure, lambda e=edge: e.jacobian, lambda e=edge: e.condition_gradient,
                 lambda e=edge: e.condition_value]
    with ThreadPoolExecutor(2) as pool:
        for job in [pool.submit(j) for j in jobs]:
            job.result()


def _solutions_per_point(kin, q, dkm_seed):
    sols = dkm_solutions(kin, q, dkm_seed)
    split = np.searchsorted(sols.owner, np.arange(1, len(q)))
    return np.split(sols.poses, split)
