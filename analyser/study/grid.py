"""The grid of a design study: geometry arguments of a robot file's ``make``, each with its values.

    b1b2=15:20:11        eleven values from 15 to 20 (both included)
    rho_max=30,32        a list (numbers, True/False, or words)
    mirrored=True        one value

The grid is the Cartesian product, in the order the parameters were given, the last one
varying fastest. Each design has an id built from its values (``b1b2=15.5,rho_max=30``),
the name of its folder, so that a rerun with a refined grid finds the designs it shares.
"""

from __future__ import annotations

import ast
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path

from ..model.errors import InputError
from ..model.loader import as_geometry_value, check_geometry_value, geometry_parameters

__all__ = ["Design", "parse_param", "make_grid", "design_id"]


@dataclass(frozen=True)
class Design:
    """One point of the grid: ``params`` go to the robot file's make()."""
    id: str
    params: dict


def _number(text: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"--param {spec}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(f"--param {spec}: {text!r} is not finite")
    return value


def _scalar(text: str):
    """A listed value: a Python literal, true/false in any case, else the text (as --param of
    the other commands reads it, `analyser.io.arguments.parameter_value`)."""
    text = text.strip()
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return {"true": True, "false": False}.get(text.lower(), text)
    return value if isinstance(value, (int, float, bool, str)) else text


def parse_param(spec: str) -> tuple[str, list]:
    """``NAME=LO:HI:COUNT`` or ``NAME=V1,V2,...`` -> (name, values).

    Range values are rounded to 12 significant digits, so that 15:20:11 gives 15.5, not
    15.499999999999998 (the value is the design's name).

    Raises
    ------
    InputError
        Naming the argument: no ``=``, a name that is not an identifier, a range whose
        bounds are not numbers or whose count is not an integer >= 1, an empty list.
    """
    name, sep, rhs = spec.partition("=")
    name = name.strip()
    if not sep or not name.isidentifier():
        raise InputError(f"--param takes NAME=LO:HI:COUNT or NAME=V1,V2,..., got {spec!r}")
    if ":" in rhs:
        parts = rhs.split(":")
        if len(parts) != 3:
            raise InputError(f"--param {spec}: a range is LO:HI:COUNT, e.g. {name}=15:20:11")
        lo, hi = _number(parts[0], spec), _number(parts[1], spec)
        try:
            count = int(parts[2])
        except ValueError:
            raise InputError(f"--param {spec}: the count {parts[2]!r} is not an integer") from None
        if count < 1:
            raise InputError(f"--param {spec}: the count must be at least 1")
        if count == 1:
            return name, [lo]
        return name, [float(f"{lo + (hi - lo) * k / (count - 1):.12g}") for k in range(count)]
    values = [_scalar(v) for v in rhs.split(",") if v.strip()]
    if not values:
        raise InputError(f"--param {spec}: no values")
    return name, values


def _fmt(value) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return f"{value:.1f}"
    return repr(value) if not isinstance(value, str) else value


def design_id(params: dict) -> str:
    """A folder name from the values, e.g. ``b1b2=15.5,rho_max=30.0``."""
    text = ",".join(f"{k}={_fmt(v)}" for k, v in params.items()) or "default"
    return re.sub(r"[^A-Za-z0-9_.=,+-]", "_", text)


def make_grid(robot: str | Path, params: dict[str, list] | list[str]) -> list[Design]:
    """The designs of a study: the product of the values, checked against make()'s arguments.

    ``params`` is {name: [values]} or a list of ``--param`` specs.

    Raises
    ------
    InputError
        For a name that the robot file's make() does not take, or one given twice.
    """
    if not isinstance(params, dict):
        parsed: dict[str, list] = {}
        for spec in params:
            name, values = parse_param(spec)
            if name in parsed:
                raise InputError(f"--param {name} is given twice")
            parsed[name] = values
        params = parsed
    known = geometry_parameters(robot)
    params = dict(params)   # (the caller's dict is not rewritten)
    for name, values in params.items():
        if name not in known:
            raise InputError(f"--param {name}: make() of {robot} has no argument {name!r} "
                             f"(it takes {', '.join(known) or 'none'})")
        if not len(values):
            raise InputError(f"--param {name}: no values")
        params[name] = [as_geometry_value(v, known[name]) for v in values]
        for v, given in zip(params[name], values):   # each as analyse and dkm take it
            check_geometry_value(name, v, known[name], f"{name}={given}")
    names = list(params)
    designs = [dict(zip(names, combo)) for combo in itertools.product(*(params[n] for n in names))]
    out = [Design(design_id(p), p) for p in designs]
    if len({d.id for d in out}) != len(out):
        raise InputError("--param: two designs have the same values (a value is repeated)")
    return out
