"""Compiled batch evaluation of casadi Functions on numpy arrays.

Calling a casadi Function from Python costs about 100 ns per element of conversion
(DESIGN.md section 3), so each robot's functions are generated as C by casadi, wrapped
in a loop over points (OpenMP, one thread per core) and compiled once with the system C
compiler into a shared library, cached on disk under a key that hashes the functions.
Where no compiler is found (or ANALYSER_NO_COMPILER=1), the same casadi Functions are
evaluated by casadi's own virtual machine over the batch: slower, same graph, same numbers
up to rounding.

Every function takes and returns column vectors; `BatchFunction` maps an (N, k) array per
input to an (N, r) array per output.
"""

from __future__ import annotations

import ctypes
import os
import tempfile
from pathlib import Path
from typing import Sequence

import casadi as ca
import numpy as np

from .ccompile import GENERATED, compile_c, compiler, threads

__all__ = ["BatchFunction", "build_library"]

_WRAPPER = """
#ifdef _OPENMP
#include <omp.h>
#endif
int batch_{name}(const double** in, double** out, long long n, int nthreads) {{
  static const long long nin[{n_in}] = {{{nin}}};
  static const long long nout[{n_out}] = {{{nout}}};
  int failed = 0;
  #pragma omp parallel num_threads(nthreads) reduction(|:failed)
  {{
    casadi_int iw[{sz_iw}]; casadi_real w[{sz_w}];
    const casadi_real* arg[{sz_arg}]; casadi_real* res[{sz_res}];
    int j;
    for (j = 0; j < {sz_arg}; ++j) arg[j] = 0;
    for (j = 0; j < {sz_res}; ++j) res[j] = 0;
    long long i;
    #pragma omp for schedule(static)
    for (i = 0; i < n; ++i) {{
      for (j = 0; j < {n_in}; ++j) arg[j] = in[j] + i * nin[j];
      for (j = 0; j < {n_out}; ++j) res[j] = out[j] + i * nout[j];
      failed |= {name}(arg, res, iw, w, 0);
    }}
  }}
  return failed;
}}
"""


def _wrapper(f: ca.Function) -> str:
    nin = [f.size1_in(j) * f.size2_in(j) for j in range(f.n_in())]
    nout = [f.size1_out(j) * f.size2_out(j) for j in range(f.n_out())]
    return _WRAPPER.format(name=f.name(), n_in=f.n_in(), n_out=f.n_out(),
                           nin=", ".join(map(str, nin)), nout=", ".join(map(str, nout)),
                           sz_iw=max(1, f.sz_iw()), sz_w=max(1, f.sz_w()),
                           sz_arg=max(1, f.sz_arg()), sz_res=max(1, f.sz_res()))


def build_library(functions: Sequence[ca.Function], label: str, key: str | None = None,
                  extra_source: str = "") -> ctypes.CDLL | None:
    """Generate C for casadi ``functions``, each with a batch wrapper, and compile it (cached).

    With a ``key`` (the robot's fingerprint and the generator's version), a cached library
    is loaded without generating its source again. ``extra_source`` is C appended to the
    generated code (loops that call the generated functions).
    """
    if compiler() is None:
        return None

    def source() -> str:
        with tempfile.TemporaryDirectory() as tmp:
            gen = ca.CodeGenerator(f"{label}.c", {"with_header": False, "casadi_int": "long long"})
            for f in functions:
                gen.add(f)
            gen.generate(tmp + os.sep)
            text = (Path(tmp) / f"{label}.c").read_text()
        return text + "".join(_wrapper(f) for f in functions) + extra_source

    return compile_c(source, label, key, optimise=GENERATED)


class BatchFunction:
    """A casadi Function evaluated on N points at once: (N, k_j) arrays in, (N, r_j) arrays out."""

    def __init__(self, f: ca.Function, lib: ctypes.CDLL | None):
        self.function = f
        self.name = f.name()
        self.n_in = [f.size1_in(j) * f.size2_in(j) for j in range(f.n_in())]
        self.n_out = [f.size1_out(j) * f.size2_out(j) for j in range(f.n_out())]
        self._c = None
        if lib is not None:
            self._c = getattr(lib, f"batch_{self.name}")
            self._c.restype = ctypes.c_int
            self._c.argtypes = [ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_void_p),
                                ctypes.c_longlong, ctypes.c_int]

    @property
    def compiled(self) -> bool:
        return self._c is not None

    def __call__(self, *inputs: np.ndarray) -> list[np.ndarray]:
        n = max(np.shape(x)[0] for x in inputs)
        ins = [np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float).reshape(-1, k), (n, k)))
               for x, k in zip(inputs, self.n_in)]
        if self._c is None:
            return self._virtual_machine(ins, n)
        outs = [np.empty((n, r)) for r in self.n_out]
        in_ptrs = (ctypes.c_void_p * len(ins))(*[a.ctypes.data for a in ins])
        out_ptrs = (ctypes.c_void_p * len(outs))(*[a.ctypes.data for a in outs])
        nthreads = threads() if n >= 2000 else 1
        self._c(in_ptrs, out_ptrs, n, nthreads)
        return outs

    def _virtual_machine(self, ins: list[np.ndarray], n: int) -> list[np.ndarray]:
        outs = [np.empty((n, r)) for r in self.n_out]
        chunk = 20000
        for start in range(0, n, chunk):
            stop = min(n, start + chunk)
            f = self.function.map(stop - start, "serial")
            res = f(*[a[start:stop].T for a in ins])
            res = res if isinstance(res, (list, tuple)) else [res]
            for o, r in zip(outs, res):
                o[start:stop] = np.array(r).reshape(-1, stop - start).T
        return outs
