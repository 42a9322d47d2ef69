"""Writing a `DKMBatch` for large batches: JSON and CSV streamed in chunks, and npz.

The text is formatted straight from the batch's arrays by a small compiled C function
(numbers as %.17g, which reads back to the same double), chunks of joint vectors at a time,
in parallel, so no Python object is built per number; without a C compiler the same text is
made in Python. The JSON is one joint vector per line, with the fields of `DKMResult.to_json`:

    [
    {"q": [14.98, 15.38, 12], "flags": [], "solutions": [{"pose": [...], "det_A": ..., "residual": ..., "status": "regular"}, ...]},
    ...
    ]

The CSV has one row per solution (a joint vector without a real solution has none):
``q_index, <joints>, <pose>, det_A, residual, status, flags`` (flags joined by "|"), and with
certification ``certified, count_certified``. The npz holds the batch's arrays.
"""

from __future__ import annotations

import ctypes
import json
from pathlib import Path
from typing import TextIO

import numpy as np

from ..numerics.cache import save_npz_atomic
from ..numerics.ccompile import compile_c, threads
from ..numerics.dkmresult import FLAGS, DKMBatch

__all__ = ["write_json", "write_csv", "save_npz"]

CHUNK = 4096  # joint vectors formatted per call

_SOURCE = r"""
#include <stdio.h>
#include <string.h>
static const char* FLAG_NAMES[3] = {"outside-limits", "near-singular", "path-failure"};

/* 17 significant digits read back to the same double; %.17g is one call (the shortest digits
   that read back would cost three) */
static char* num(char* p, double x) { return p + sprintf(p, "%.17g", x); }
static char* str(char* p, const char* s) { size_t k = strlen(s); memcpy(p, s, k); return p + k; }

/* JSON lines of joint vectors [a, b); why_text: strings separated by '\0', why_at their starts */
long long dkm_json(long long a, long long b, int n, const double* q, const long long* offsets,
                   const double* poses, const double* det, const double* res, const signed char* near,
                   const unsigned char* flags, const signed char* cert, const signed char* count_cert,
                   const long long* why, const char* why_text, const long long* why_at, char* buf) {
  char* p = buf;
  long long i, s; int j, f, first;
  for (i = a; i < b; ++i) {
    p = str(p, i == 0 ? "{\"q\": [" : ",\n{\"q\": [");
    for (j = 0; j < n; ++j) { if (j) p = str(p, ", "); p = num(p, q[i * n + j]); }
    p = str(p, "], \"flags\": [");
    for (f = 0, first = 1; f < 3; ++f) if (flags[i] >> f & 1) {
      p = str(p, first ? "\"" : ", \""); p = str(p, FLAG_NAMES[f]); p = str(p, "\""); first = 0;
    }
    p = str(p, "], \"solutions\": [");
    for (s = offsets[i]; s < offsets[i + 1]; ++s) {
      p = str(p, s == offsets[i] ? "{\"pose\": [" : ", {\"pose\": [");
      for (j = 0; j < n; ++j) { if (j) p = str(p, ", "); p = num(p, poses[s * n + j]); }
      p = str(p, "], \"det_A\": "); p = num(p, det[s]);
      p = str(p, ", \"residual\": "); p = num(p, res[s]);
      p = str(p, near[s] ? ", \"status\": \"near-singular\"" : ", \"status\": \"regular\"");
      if (cert) p = str(p, cert[s] ? ", \"certified\": true}" : ", \"certified\": false}");
      else p = str(p, "}");
    }
    p = str(p, "]");
    if (count_cert) {
      p = str(p, count_cert[i] ? ", \"count_certified\": true, \"why\": \"" : ", \"count_certified\": false, \"why\": \"");
      p = str(p, why_text + why_at[why[i]]); p = str(p, "\"");
    }
    p = str(p, "}");
  }
  return p - buf;
}

/* JSON of the joint vectors [bounds[t], bounds[t + 1]) for t < T, each range into buf + at[t];
   its length into len[t] */
int dkm_json_ranges(int T, const long long* bounds, const long long* at, long long* len, int n, const double* q,
                    const long long* offsets, const double* poses, const double* det, const double* res,
                    const signed char* near, const unsigned char* flags, const signed char* cert,
                    const signed char* count_cert, const long long* why, const char* why_text,
                    const long long* why_at, char* buf, int nthreads) {
  int t;
  #pragma omp parallel for num_threads(nthreads) schedule(dynamic, 1)
  for (t = 0; t < T; ++t)
    len[t] = dkm_json(bounds[t], bounds[t + 1], n, q, offsets, poses, det, res, near, flags, cert, count_cert,
                      why, why_text, why_at, buf + at[t]);
  return 0;
}

/* CSV rows of the solutions of joint vectors [a, b) */
long long dkm_csv(long long a, long long b, int n, const double* q, const long long* offsets,
                  const double* poses, const double* det, const double* res, const signed char* near,
                  const unsigned char* flags, const signed char* cert, const signed char* count_cert, char* buf) {
  char* p = buf;
  long long i, s; int j, f, first;
  for (i = a; i < b; ++i) for (s = offsets[i]; s < offsets[i + 1]; ++s) {
    p += sprintf(p, "%lld", i);
    for (j = 0; j < n; ++j) { *p++ = ','; p = num(p, q[i * n + j]); }
    for (j = 0; j < n; ++j) { *p++ = ','; p = num(p, poses[s * n + j]); }
    *p++ = ','; p = num(p, det[s]); *p++ = ','; p = num(p, res[s]);
    p = str(p, near[s] ? ",near-singular," : ",regular,");
    for (f = 0, first = 1; f < 3; ++f) if (flags[i] >> f & 1) {
      if (!first) *p++ = '|';
      p = str(p, FLAG_NAMES[f]); first = 0;
    }
    if (cert) { p = str(p, cert[s] ? ",1" : ",0"); p = str(p, count_cert[i] ? ",1" : ",0"); }
    *p++ = '\n';
  }
  return p - buf;
}
"""

_LIB = []


def _library():
    if not _LIB:
        lib = compile_c(_SOURCE, "dkm_output")
        if lib is not None:
            vp, ll = ctypes.c_void_p, ctypes.c_longlong
            lib.dkm_json.restype = lib.dkm_csv.restype = ll
            lib.dkm_json.argtypes = [ll, ll, ctypes.c_int] + [vp] * 13
            lib.dkm_csv.argtypes = [ll, ll, ctypes.c_int] + [vp] * 10
            lib.dkm_json_ranges.restype = ctypes.c_int
            lib.dkm_json_ranges.argtypes = [ctypes.c_int, vp, vp, vp, ctypes.c_int] + [vp] * 13 + [ctypes.c_int]
        _LIB.append(lib)
    return _LIB[0]


def _arrays(batch: DKMBatch) -> dict:
    certified = batch.certified is not None
    return dict(q=np.ascontiguousarray(batch.q, dtype=float), offsets=np.ascontiguousarray(batch.offsets, dtype=np.int64),
                poses=np.ascontiguousarray(batch.poses, dtype=float), det=np.ascontiguousarray(batch.det_A, dtype=float),
                res=np.ascontiguousarray(batch.residual, dtype=float),
                near=np.ascontiguousarray(batch.near_singular, dtype=np.int8),
                flags=np.ascontiguousarray(batch.flag_bits, dtype=np.uint8),
                cert=np.ascontiguousarray(batch.certified, dtype=np.int8) if certified else None,
                count=np.ascontiguousarray(batch.count_certified, dtype=np.int8) if certified else None)


def _ptr(a) -> int | None:
    return None if a is None else a.ctypes.data


def _chunks(batch: DKMBatch):
    """(a, b, bytes needed at most) per chunk of joint vectors."""
    n, N = batch.q.shape[1], len(batch.q)
    per_q, per_sol = 160 + 26 * n, 140 + 26 * 2 * n
    for a in range(0, N, CHUNK):
        b = min(N, a + CHUNK)
        sols = int(batch.offsets[b] - batch.offsets[a])
        yield a, b, per_q * (b - a) + per_sol * sols + 64


def write_json(batch: DKMBatch, stream: TextIO) -> None:
    """The batch as a JSON list, one joint vector per line, streamed to ``stream``."""
    lib = _library()
    stream.write("[\n")
    if lib is None or len(batch) == 0:
        for i, res in enumerate(batch):
            stream.write(("" if i == 0 else ",\n") + json.dumps(res.to_json()))
    else:
        arr = _arrays(batch)
        why_index = why_text = why_at = None
        if batch.why is not None:
            texts, index = np.unique(np.array(batch.why, dtype=object).astype(str), return_inverse=True)
            escaped = [json.dumps(str(t))[1:-1].encode() for t in texts]
            why_text = np.frombuffer(b"\0".join(escaped) + b"\0", dtype=np.uint8).copy()
            why_at = np.concatenate([[0], np.cumsum([len(e) + 1 for e in escaped])[:-1]]).astype(np.int64)
            why_index = index.astype(np.int64)
        chunks = list(_chunks(batch))
        group = 4 * threads()  # chunks formatted in parallel, then written in order
        for g in range(0, len(chunks), group):
            part = chunks[g:g + group]
            bounds = np.array([c[0] for c in part] + [part[-1][1]], dtype=np.int64)
            sizes = np.array([c[2] for c in part], dtype=np.int64)
            at = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
            lengths = np.zeros(len(part), dtype=np.int64)
            buf = ctypes.create_string_buffer(int(sizes.sum()))
            lib.dkm_json_ranges(len(part), bounds.ctypes.data, at.ctypes.data, lengths.ctypes.data, batch.q.shape[1],
                                *[_ptr(arr[k]) for k in ("q", "offsets", "poses", "det", "res", "near", "flags",
                                                         "cert", "count")],
                                _ptr(why_index), _ptr(why_text), _ptr(why_at), buf, threads())
            base = ctypes.addressof(buf)
            for start, length in zip(at.tolist(), lengths.tolist()):
                stream.write(ctypes.string_at(base + start, length).decode())
    stream.write("\n]\n")


def write_csv(batch: DKMBatch, stream: TextIO, joints: list[str], pose: list[str]) -> None:
    """One CSV row per solution (see the module docstring), streamed to ``stream``."""
    head = ["q_index", *joints, *pose, "det_A", "residual", "status", "flags"]
    certified = batch.certified is not None
    stream.write(",".join(head + (["certified", "count_certified"] if certified else [])) + "\n")
    lib = _library()
    if lib is None:
        for i, res in enumerate(batch):
            for s in range(len(res)):
                row = [str(i), *(f"{v:.17g}" for v in res.q), *(f"{v:.17g}" for v in res.poses[s]),
                       f"{res.det_A[s]:.17g}", f"{res.residual[s]:.17g}", res.status[s], "|".join(res.flags)]
                if certified:
                    row += [str(int(res.certified[s])), str(int(res.count_certified))]
                stream.write(",".join(row) + "\n")
        return
    arr = _arrays(batch)
    for a, b, size in _chunks(batch):
        buf = ctypes.create_string_buffer(size + 20 * (b - a))
        length = lib.dkm_csv(a, b, batch.q.shape[1], *[_ptr(arr[k]) for k in ("q", "offsets", "poses", "det", "res",
                                                                               "near", "flags", "cert", "count")], buf)
        stream.write(ctypes.string_at(buf, length).decode())


def save_npz(batch: DKMBatch, path: str | Path) -> None:
    """The batch's arrays in an npz file (flags as bits: flag_names[b] for bit b)."""
    arrays = dict(q=batch.q, owner=batch.owner, offsets=batch.offsets, counts=batch.counts, poses=batch.poses,
                  det_A=batch.det_A, residual=batch.residual, cond_A=batch.cond_A, near_singular=batch.near_singular,
                  flag_bits=batch.flag_bits, flag_names=np.array(FLAGS))
    if batch.certified is not None:
        arrays.update(certified=batch.certified, count_certified=batch.count_certified,
                      why=np.array(batch.why, dtype=str))
    save_npz_atomic(Path(path), **arrays)
