"""The `analyser` command line.

    analyser robots                                   list the shipped robots
    analyser dkm ROBOT --q 14.98 15.38 12.0           all direct-kinematic solutions
    analyser dkm ROBOT --q-file FILE [--json|--csv]   one joint vector per line; --npz FILE, --certify
    analyser analyse ROBOT [--depth D] [--out DIR]    the whole analysis
    analyser path ROBOT --q Q... --from I --to J      an assembly-mode changing trajectory
    analyser cusps ROBOT --section rho1=14.98         cusp points of g(S) in a section (in Q for 2 joints)
    analyser sweep ROBOT --param b1b2=15:20:11 --out DIR   a design study over a grid of geometries
    analyser report DIR                               the HTML page of an analysis or a sweep folder

Errors in the input (a malformed robot file, a wrong number of joints, NaN) print one
line on stderr and exit with code 2; an analysis that contradicts itself exits with code 3; an
allocation the machine refuses (MemoryError) with code 4.
The commands themselves are in `analyser.io.commands`.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys

from ..model.errors import AnalyserError
from .commands import cmd_analyse, cmd_cusps, cmd_dkm, cmd_path, cmd_report, cmd_robots, cmd_sweep

__all__ = ["main"]


def _seed(text: str) -> int:
    """A seed argument: a non-negative integer (numpy's generators take no other)."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}")
    return value


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="analyser", description="Uniqueness domains of parallel manipulators.")
    sub = p.add_subparsers(dest="command", required=True)
    rb = sub.add_parser("robots", help="list the shipped robots; with a name, its documentation and geometry")
    rb.add_argument("name", nargs="?", help="a shipped robot's name or the path of a robot file")
    rb.set_defaults(run=cmd_robots)
    d = sub.add_parser("dkm", help="all real direct-kinematic solutions of joint vectors")
    d.add_argument("robot", help="a shipped robot's name or the path of a robot file")
    src = d.add_mutually_exclusive_group(required=True)
    src.add_argument("--q", type=float, nargs="+", metavar="Q", help="one joint vector")
    src.add_argument("--q-file", metavar="FILE", help="joint vectors, one per line")
    d.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="a geometry argument of the robot file's make(), e.g. mirrored=True")
    out = d.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print JSON on stdout (one joint vector per line)")
    out.add_argument("--csv", action="store_true", help="print CSV on stdout, one row per solution")
    d.add_argument("--npz", metavar="FILE", help="write the solutions' arrays to an npz file")
    d.add_argument("--certify", action="store_true",
                   help="prove each solution and the real count (Krawczyk test on boxes around them)")
    d.add_argument("--dkm-seed", type=_seed, help="seed of the DKM start system (as for analyse)")
    d.add_argument("--plot", metavar="FILE", help="draw every assembly mode (PNG)")
    d.set_defaults(run=cmd_dkm)
    a = sub.add_parser("analyse", help="the whole analysis: W, Q, singular sets, aspects, characteristic "
                                       "surfaces, basic regions, joint-space and uniqueness domains")
    a.add_argument("robot", help="a shipped robot's name or the path of a robot file")
    a.add_argument("--preset", default="default", help="fast, default or fine")
    a.add_argument("--depth", type=int, help="workspace tree depth (2^depth cells per axis)")
    a.add_argument("--joint-depth", type=int,
                   help="the fine joint grid's depth around g(S) (default: --depth + 3, at most 33 // n)")
    a.add_argument("--seed", type=_seed, help="seed of the sampled joint vectors (default 0)")
    a.add_argument("--dkm-seed", type=_seed, help="seed of the monodromy loops of the DKM start system")
    a.add_argument("--out", metavar="DIR", help="output folder (default out/ROBOT: the name, or the robot file's stem)")
    a.add_argument("--mode", type=int, metavar="K", help="analyse working mode K only (default: every mode, "
                                                         "each in DIR/mode_K, side by side in DIR/modes.txt)")
    a.add_argument("--param", action="append", metavar="NAME=VALUE", help="a geometry argument of make()")
    a.add_argument("--w-section", action="append", metavar="SYMBOL=VALUE",
                   help="the pose section plane of the figures, e.g. phi=0.5")
    a.add_argument("--q-section", action="append", metavar="SYMBOL=VALUE",
                   help="the joint section plane of the figures, e.g. rho1=14.98")
    a.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    a.add_argument("--vtu", action="store_true", help="also export the trees as VTU for ParaView")
    a.add_argument("--no-cache", action="store_true", help="recompute even if a cached result exists")
    a.add_argument("--report", action="store_true", help="also write report.html, one self-contained page")
    a.add_argument("--progress", action="store_true",
                   help="progress on stderr even where it is not a terminal, as plain lines for a log (each "
                        "step's start and end, and a line every 30 s within a step)")
    a.set_defaults(run=cmd_analyse)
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
    sw.set_defaults(run=cmd_sweep)
    rp = sub.add_parser("report", help="one self-contained HTML page for an analysis folder or a sweep folder")
    rp.add_argument("dir", metavar="DIR", help="a folder written by analyse --out or by sweep")
    rp.set_defaults(run=cmd_report)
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
    pa.set_defaults(run=cmd_path)
    cu = sub.add_parser("cusps", help="cusp points of the image of the singular surface in a joint section "
                                      "(in Q itself for a 2-DOF robot)")
    cu.add_argument("robot")
    cu.add_argument("--section", action="append", metavar="JOINT=VALUE",
                    help="the n - 2 fixed joints of the 2-D section, e.g. rho1=14.98 (none for n = 2)")
    cu.add_argument("--json", action="store_true", help="print JSON on stdout")
    cu.add_argument("--csv", metavar="FILE", help="write the cusps as CSV")
    cu.add_argument("--plot", metavar="FILE", help="the section with g(S) and its cusps (PNG)")
    _analysis_flags(cu)
    cu.set_defaults(run=cmd_cusps)
    return p


def _analysis_flags(parser, geometry: bool = True) -> None:
    """The options that choose the analysis a command works on (as for analyse); with
    ``geometry``, also --param and --no-cache."""
    flags = [("--preset", dict(default="default")), ("--depth", dict(type=int)), ("--joint-depth", dict(type=int)),
             ("--seed", dict(type=_seed)), ("--dkm-seed", dict(type=_seed))]
    if geometry:
        flags += [("--param", dict(action="append")), ("--no-cache", dict(action="store_true"))]
    for flag, kw in flags:
        parser.add_argument(flag, **kw, help="as for analyse")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    # "-inf" or "-1e5" would read as an option to argparse: a leading space keeps a negative
    # number a value (float reads it); no option of analyser's looks like a number
    argv = [" " + a if a.startswith("-") and _is_number(a) else a for a in argv]
    args = _parser().parse_args(argv)
    try:
        code = args.run(args)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return code
    except AnalyserError as exc:
        print(f"analyser: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("analyser: interrupted", file=sys.stderr)
        return 130
    except MemoryError as exc:
        # numpy refuses an allocation larger than the machine can give (a finer preset than it
        # holds); the memory grown little by little is the kernel's to end, without a message
        detail = f" ({exc})" if str(exc) else ""
        print(f"analyser: error: out of memory{detail}: a coarser preset (--preset fast) or a smaller "
              "--depth or --joint-depth needs less (the README gives each library robot's peak memory)",
              file=sys.stderr)
        return 4
    except BrokenPipeError:
        # the reader (head, say) has gone: stop quietly, and keep Python from complaining at exit
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 141
    except OSError as exc:
        # a file that could not be read or written (a full disk, a folder gone): the paths are
        # checked before the work where they can be (`analyser.io.arguments`), the rest said here
        where = f"{exc.filename}: " if exc.filename is not None else ""
        print(f"analyser: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def run() -> int:
    """The ``analyser`` command: `main`, then the process ends without the garbage collector's last
    pass over every object the analysis left (sympy's and casadi's: 0.2-0.4 s at exit, measured).
    Interrupted, it ends at once, without waiting for a compiled loop that a thread beside is
    still in (the analysis's W side: seconds, a minute at the fine preset); files are only ever
    written whole (renamed into place), so none is left half written (a cache write still
    queued is dropped)."""
    code = main()
    if code == 130:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    gc.freeze()
    return code


if __name__ == "__main__":
    sys.exit(run())
