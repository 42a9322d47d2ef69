"""The system C compiler, used to build shared libraries once and cache them on disk.

Both the casadi-generated kinematics (`analyser.numerics.codegen`) and the interval
enclosures (`analyser.numerics.interval_c`) are C compiled here. Where no compiler is
found (or ANALYSER_NO_COMPILER=1), `compile_c` returns None and callers fall back to a
slower path that computes the same numbers.

A library is cached under a key: the hash of its source, or, where computing the source
is itself costly (symbolic work), a key the caller derives from what the source is made
of (the robot's fingerprint and the generator's code), so that a warm cache skips the
symbolic work entirely.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

from .cache import cache_dir

__all__ = ["compiler", "threads", "sharing_cores", "compile_c", "code_version", "OPTIMISE", "GENERATED"]

CODEGEN_VERSION = "3"


def compiler() -> str | None:
    """The C compiler to use, or None (ANALYSER_NO_COMPILER=1 forces the fallback)."""
    if os.environ.get("ANALYSER_NO_COMPILER", "") not in ("", "0"):
        return None
    return shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")


_SHARING = [0]
_SHARING_LOCK = threading.Lock()


def threads() -> int:
    """Threads for batch loops: ANALYSER_THREADS, else the machine's cores; divided among the
    Python threads that run compiled loops side by side (`sharing_cores`)."""
    n = max(1, int(os.environ.get("ANALYSER_THREADS", os.cpu_count() or 1)))
    return max(1, n // max(1, _SHARING[0]))


@contextmanager
def sharing_cores():
    """Within the block, this Python thread is one of several running compiled loops side by side:
    while k of them are, each loop uses 1/k of the threads (on two cores, one each instead of
    four threads on two cores: 0.4 s of the 3-RPR's default analysis, measured)."""
    with _SHARING_LOCK:
        _SHARING[0] += 1
    try:
        yield
    finally:
        with _SHARING_LOCK:
            _SHARING[0] -= 1


def code_version(*modules) -> str:
    """A hash of the source files of ``modules`` and of the versions of sympy and casadi, which
    write the code too (cse, casadi's code generator): a cache key part that changes with the
    generator's code."""
    from importlib.metadata import version

    h = hashlib.sha256(f"{CODEGEN_VERSION} sympy {version('sympy')} casadi {version('casadi')}".encode())
    for m in modules:
        h.update(Path(m.__file__).read_bytes())
    return h.hexdigest()[:12]


# -O2, not -O3: the 3-RPR's ten libraries compile in 4.8 s instead of 6.6 s (one thread), and
# their kernels (interval enclosures, zonotope marking, DKM tracking) ran as fast (within 5 %:
# measured). The generated code (casadi's functions with their batch loops and the DKM
# tracker's loop compiled with them, the interval enclosures, the Krawczyk tests: long
# straight-line expressions) is compiled with -O1: the 3-RPR's set-up 3.9 -> 3.0 s on two
# cores, its analysis's steps and the DKM as fast (measured); the other hand-written kernels
# (zonotope marking, joint-grid volumes, condition numbers) keep -O2. No contraction of
# multiply-adds into FMA instructions at any level: the same bits on every machine and level.
OPTIMISE = "-O2"
GENERATED = "-O1"
NO_CONTRACTION = "-ffp-contract=off"


def compile_c(source: str | Callable[[], str], label: str, key: str | None = None,
              optimise: str = OPTIMISE) -> ctypes.CDLL | None:
    """Compile C ``source`` into a shared library, cached on disk; None without a compiler.

    ``source`` may be a callable producing the source: with a ``key``, it is only called
    when the library for that key is not cached yet. Without a key, the key is the hash
    of the source. OpenMP is used where the compiler has it; ``optimise`` is the compiler's
    optimisation flag (GENERATED for generated code), part of the key.
    """
    cc = compiler()
    if cc is None:
        return None
    if key is None:
        source = source() if callable(source) else source
        key = hashlib.sha256(source.encode()).hexdigest()[:24]
    folder = cache_dir() / "lib"
    folder.mkdir(parents=True, exist_ok=True)
    key = hashlib.sha256(f"{CODEGEN_VERSION} {cc} {optimise} {NO_CONTRACTION} {key}".encode()).hexdigest()[:24]
    lib_path = folder / f"{label}-{key}.so"
    if not lib_path.exists():
        text = source() if callable(source) else source
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            src = Path(tmp) / f"{label}.c"
            src.write_text(text)
            tmp_lib = Path(tmp) / "lib.so"
            for flags in (["-fopenmp"], []):  # without libgomp, one thread
                # no semantic interposition: calls between the library's own functions can be inlined
                cmd = [cc, optimise, NO_CONTRACTION, "-fPIC", "-fno-semantic-interposition", "-shared", *flags,
                       str(src), "-o", str(tmp_lib), "-lm"]
                if subprocess.run(cmd, capture_output=True).returncode == 0:
                    break
            else:
                return None
            os.replace(tmp_lib, lib_path)  # atomic: a reader never sees half a library
    return ctypes.CDLL(str(lib_path))
