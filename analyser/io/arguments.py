"""The command line's arguments, read and checked before any long computation: geometry
parameters, joint vectors (given or in a file), section planes, and the files and folders
written, each error naming the argument."""

from __future__ import annotations

import ast
import io
import json
import math
import os
import warnings
from pathlib import Path

import numpy as np

from ..model.errors import InputError
from ..model.loader import as_geometry_value, check_geometry_value, geometry_parameters, robot_file
from ..result import ROBOT_FILE

__all__ = ["geometry", "parameter_value", "finite", "writable_folder", "default_folder", "writable_file", "read_q_file",
           "assignments"]

_WORDS = {"true": True, "false": False, "nan": math.nan, "inf": math.inf, "+inf": math.inf, "-inf": -math.inf}


def parameter_value(text: str, default=None):
    """A geometry argument's value from the command line: a Python literal, else true/false,
    nan, inf in any case (unless make()'s ``default`` is a string), else the text itself; 0 and 1
    where the default is a bool are False and True."""
    try:
        v = ast.literal_eval(text.strip())
    except (ValueError, SyntaxError):
        v = text if isinstance(default, str) else _WORDS.get(text.strip().lower(), text)
    return as_geometry_value(v, default)


def geometry(args) -> dict:
    """The --param NAME=VALUE geometry arguments: Python literals, true/false in any case; a value
    is refused where it is not finite, or not a number (or a bool) where make()'s default is one."""
    defaults = geometry_parameters(args.robot) if args.param else {}
    out = {}
    for item in args.param or []:
        key, sep, value = item.partition("=")
        if not sep or not key.isidentifier():
            raise InputError(f"--param takes NAME=VALUE, got {item!r}")
        default = defaults.get(key)
        v = parameter_value(value, default)
        check_geometry_value(key, v, default, item)
        out[key] = v
    return out


def finite(values, flag: str) -> None:
    """Refuse NaN and infinite values of the argument ``flag``."""
    if not np.isfinite(np.asarray(values, dtype=float)).all():
        raise InputError(f"{flag} {' '.join(f'{v:g}' for v in values)}: every value must be a finite number")


def writable_folder(path: Path, flag: str) -> Path:
    """``path`` as an output folder, created if need be, checked before any long computation."""
    if path.exists() and not path.is_dir():
        raise InputError(f"{flag} {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{flag} {path}: cannot create the folder ({exc.strerror})") from None
    if not os.access(path, os.W_OK):
        raise InputError(f"{flag} {path}: the folder is not writable")
    return path


def default_folder(name_or_path) -> Path:
    """out/ and the robot's name or file stem; refused (give --out) where that folder holds the
    analysis of another robot file (its robot.json, or its modes'), as two files named rpr2.py
    in two folders would share it."""
    out = Path("out") / Path(name_or_path).stem
    mine = robot_file(name_or_path)
    for record in [out / ROBOT_FILE, *sorted(out.glob(f"mode_*/{ROBOT_FILE}"))]:
        try:
            theirs = Path(json.loads(record.read_text())["robot_file"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if theirs != mine and theirs.exists():   # (a record of a file since moved or deleted: stale)
            raise InputError(f"{out} holds the analysis of {theirs} ({record.name}): give --out DIR to analyse {mine}")
    return out


def writable_file(path: str | None, flag: str, suffix: str | None = None) -> str | None:
    """``path`` as an output file (with ``suffix`` added where it has none), its folder existing
    and writable, checked before any long computation; None stays None."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir() or not p.name or p.name in (".", ".."):
        raise InputError(f"{flag} {path}: is a folder, give a file name")
    if suffix and not p.suffix:
        p = p.with_name(p.name + suffix)
    if p.is_dir():
        raise InputError(f"{flag} {path}: {p} is a folder, give a file name")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"{flag} {path}: {folder} is a file, not a folder" if folder.exists() else
                         f"{flag} {path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InputError(f"{flag} {path}: cannot write there")
    return str(p)


def read_q_file(path: str, n: int) -> np.ndarray:
    """Joint vectors from a text file: one per line, numbers separated by spaces or commas, # comments.

    numpy's reader parses a well-formed file; any other is read line by line, so that the
    error names the line."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise InputError(f"--q-file {path}: {exc.strerror}") from None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            q = np.loadtxt(io.StringIO(text.replace(",", " ")), comments="#", ndmin=2)
        if q.ndim == 2 and q.shape[1] == n and len(q) and np.isfinite(q).all():
            return q
    except ValueError:
        pass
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


def assignments(items: list[str] | None, what: str) -> dict[str, float]:
    """SYMBOL=NUMBER arguments (the section planes) as {symbol name: value}; ``what`` names the flag."""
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
