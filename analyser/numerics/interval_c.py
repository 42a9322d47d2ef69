"""Interval enclosures compiled to C: the same operations as `analyser.numerics.interval`'s numpy ones.

The sympy trees (after common-subexpression elimination) are walked once with an
operation set that writes C instead of computing, so the C code applies exactly the
numpy path's operations, rounding outward with nextafter by the same number of ulps.
The generated function loops over boxes with OpenMP. Where no C compiler is found,
`compile_intervals` returns None and the numpy path is used.
"""

from __future__ import annotations

import ctypes

import numpy as np

from .ccompile import GENERATED, compile_c, threads
from .interval import walk

__all__ = ["compile_intervals"]

RUNTIME = r"""
#include <math.h>
typedef struct { double l, h; } I;
static inline I iv(double l, double h) { I r; r.l = l; r.h = h; return r; }
#include <stdint.h>
#include <string.h>
/* nextafter(a, -inf) and nextafter(a, +inf), inlined: one step of the bit pattern, down (up)
   whatever the sign (the sign bit, 1 for a negative a, 0 else: no branch on the sign); zeros,
   infinities and NaNs apart, in a branch rarely taken, found by one unsigned comparison (|a|'s
   bits minus 1 wrap around at zero and pass those of the largest finite number at infinity) */
static inline double DN(double a) {
  uint64_t u; memcpy(&u, &a, 8);
  if (__builtin_expect((u & 0x7fffffffffffffffULL) - 1 >= 0x7fefffffffffffffULL, 0))
    return a == 0.0 ? -4.9406564584124654e-324 : a == INFINITY ? 1.7976931348623157e308 : a;
  int64_t i; memcpy(&i, &a, 8); i += 2 * (int64_t)((uint64_t)i >> 63) - 1; memcpy(&a, &i, 8); return a;
}
static inline double UP(double a) {
  uint64_t u; memcpy(&u, &a, 8);
  if (__builtin_expect((u & 0x7fffffffffffffffULL) - 1 >= 0x7fefffffffffffffULL, 0))
    return a == 0.0 ? 4.9406564584124654e-324 : a == -INFINITY ? -1.7976931348623157e308 : a;
  int64_t i; memcpy(&i, &a, 8); i += 1 - 2 * (int64_t)((uint64_t)i >> 63); memcpy(&a, &i, 8); return a;
}
/* fmax and fmin as C99 has them (a NaN operand gives the other), inlined: at -O1 and -O2 gcc
   calls libm's through the PLT, a quarter of an enclosure's time (measured) */
static inline double FMAX(double a, double b) { return a != a ? b : b != b ? a : a > b ? a : b; }
static inline double FMIN(double a, double b) { return a != a ? b : b != b ? a : a < b ? a : b; }
static inline double DNk(double a, int k) { while (k-- > 0) a = DN(a); return a; }
static inline double UPk(double a, int k) { while (k-- > 0) a = UP(a); return a; }
/* signs first, as the numpy evaluator: operands whose signs fix the result's keep it */
static inline I signed_iv(double l, double h, int nonneg, int nonpos) {
  return iv(nonneg ? FMAX(l, 0.0) : l, nonpos ? FMIN(h, 0.0) : h);
}
/* signed_iv's clamps in I_add and I_mul as plain comparisons, the flags as bitwise operators:
   a bound clamped there is no NaN (an operand's NaN bound fails its sign test; I_mul has replaced
   a NaN product), so the result is the same, with a fifth of the instructions fewer */
static inline I I_add(I a, I b) {
  double l = DN(a.l + b.l), h = UP(a.h + b.h);
  if ((a.l >= 0) & (b.l >= 0)) l = l > 0.0 ? l : 0.0;
  if ((a.h <= 0) & (b.h <= 0)) h = h < 0.0 ? h : 0.0;
  return iv(l, h);
}
/* min and max of two products, by comparison (no library call): a NaN among them is replaced
   below, and the sign of a zero bound is lost to DN and UP alike */
static inline double MIN2(double a, double b) { return b < a ? b : a; }
static inline double MAX2(double a, double b) { return b > a ? b : a; }
static inline I I_mul(I a, I b) {
  double p1 = a.l * b.l, p2 = a.l * b.h, p3 = a.h * b.l, p4 = a.h * b.h;
  double lo = MIN2(MIN2(p1, p2), MIN2(p3, p4)), hi = MAX2(MAX2(p1, p2), MAX2(p3, p4));
  if (__builtin_expect((p1 != p1) | (p2 != p2) | (p3 != p3) | (p4 != p4), 0)) { lo = -INFINITY; hi = INFINITY; }
  int pa = a.l >= 0, na = a.h <= 0, pb = b.l >= 0, nb = b.h <= 0;
  lo = DN(lo); hi = UP(hi);
  if ((pa & pb) | (na & nb)) lo = lo > 0.0 ? lo : 0.0;
  if ((pa & nb) | (na & pb)) hi = hi < 0.0 ? hi : 0.0;
  return iv(lo, hi);
}
static inline I I_scale(double c, I a) {
  return c >= 0 ? signed_iv(DN(c * a.l), UP(c * a.h), a.l >= 0, a.h <= 0)
                : signed_iv(DN(c * a.h), UP(c * a.l), a.h <= 0, a.l >= 0);
}
static inline I I_recip(I a) {
  if ((a.l < 0 && a.h > 0) || (a.l == 0 && a.h == 0)) return iv(-INFINITY, INFINITY);
  return iv(a.h == 0 ? -INFINITY : DN(1.0 / a.h), a.l == 0 ? INFINITY : UP(1.0 / a.l));
}
static inline double ipow(double x, int k) { double r = 1; while (k-- > 0) r *= x; return r; }
static inline I I_pow(I a, int k) {
  if (k == 0) return iv(1.0, 1.0);
  if (k < 0) return I_pow(I_recip(a), -k);
  double lo = ipow(a.l, k), hi = ipow(a.h, k);
  if (k % 2) return signed_iv(DNk(lo, k), UPk(hi, k), a.l >= 0, a.h <= 0);
  double low = (a.l <= 0 && a.h >= 0) ? 0.0 : FMIN(lo, hi);
  return iv(FMAX(DNk(low, k), 0.0), UPk(FMAX(lo, hi), k));
}
static inline I I_sqrt(I a) { return iv(FMAX(DN(sqrt(FMAX(a.l, 0.0))), 0.0), UP(sqrt(FMAX(a.h, 0.0)))); }
static inline int contains(I a, double p, double period) {
  double k = ceil((a.l - p) / period - 1e-12);
  return p + k * period <= a.h + 1e-12 * (1 + fabs(a.h));
}
static inline I I_sin(I a) {
  if (!(a.h - a.l < 2 * M_PI)) return iv(-1.0, 1.0);
  double s1 = sin(a.l), s2 = sin(a.h), lo = FMIN(s1, s2), hi = FMAX(s1, s2);
  if (contains(a, M_PI / 2, 2 * M_PI)) hi = 1.0;
  if (contains(a, -M_PI / 2, 2 * M_PI)) lo = -1.0;
  return iv(FMAX(DNk(lo, 4), -1.0), FMIN(UPk(hi, 4), 1.0));
}
static inline I I_cos(I a) {
  if (!(a.h - a.l < 2 * M_PI)) return iv(-1.0, 1.0);
  double s1 = cos(a.l), s2 = cos(a.h), lo = FMIN(s1, s2), hi = FMAX(s1, s2);
  if (contains(a, 0.0, 2 * M_PI)) hi = 1.0;
  if (contains(a, M_PI, 2 * M_PI)) lo = -1.0;
  return iv(FMAX(DNk(lo, 4), -1.0), FMIN(UPk(hi, 4), 1.0));
}
static inline I I_exp(I a) { double l = DNk(exp(a.l), 4); return iv(l < 0 ? 0.0 : l, UPk(exp(a.h), 4)); }
static inline I I_log(I a) { return iv(DNk(log(FMAX(a.l, 0.0)), 4), UPk(log(FMAX(a.h, 0.0)), 4)); }
static inline I I_atan(I a) { return iv(DNk(atan(a.l), 4), UPk(atan(a.h), 4)); }
/* min, max and a clamp that keep a NaN, as numpy's minimum, maximum and clip do */
static inline double NMIN(double a, double b) { return (a != a || b != b) ? NAN : FMIN(a, b); }
static inline double NMAX(double a, double b) { return (a != a || b != b) ? NAN : FMAX(a, b); }
static inline double CLAMP1(double a) { return a < -1.0 ? -1.0 : a > 1.0 ? 1.0 : a; }
static inline I I_tan(I a) {
  if (!(a.h - a.l < M_PI) || contains(a, M_PI / 2, M_PI)) return iv(-INFINITY, INFINITY);
  return iv(DNk(tan(a.l), 4), UPk(tan(a.h), 4));
}
static inline I I_sinh(I a) { return iv(DNk(sinh(a.l), 4), UPk(sinh(a.h), 4)); }
static inline I I_tanh(I a) { return iv(DNk(tanh(a.l), 4), UPk(tanh(a.h), 4)); }
static inline I I_cosh(I a) {
  double far = NMAX(fabs(a.l), fabs(a.h));
  double near = (a.l <= 0 && a.h >= 0) ? 0.0 : NMIN(fabs(a.l), fabs(a.h));
  return iv(NMAX(DNk(cosh(near), 4), 1.0), UPk(cosh(far), 4));
}
/* acos and asin with the argument clamped into [-1, 1] (the caller treats the rest apart) */
static inline I I_asin(I a) { return iv(DNk(asin(CLAMP1(a.l)), 4), UPk(asin(CLAMP1(a.h)), 4)); }
static inline I I_acos(I a) { return iv(NMAX(DNk(acos(CLAMP1(a.h)), 4), 0.0), UPk(acos(CLAMP1(a.l)), 4)); }
static inline I I_abs(I a) {
  if (a.l >= 0) return a;
  if (a.h <= 0) return iv(-a.h, -a.l);
  return iv(0.0, NMAX(-a.l, a.h));
}
static inline double SGN(double a) { return a != a ? a : (double)((a > 0) - (a < 0)); }
static inline double HVS(double a) { return a != a ? a : a > 0 ? 1.0 : a < 0 ? 0.0 : 0.5; }
static inline I I_sign(I a) { return iv(SGN(a.l), SGN(a.h)); }
static inline I I_heaviside(I a) { return iv(HVS(a.l), HVS(a.h)); }
static inline I I_min(I a, I b) { return iv(NMIN(a.l, b.l), NMIN(a.h, b.h)); }
static inline I I_max(I a, I b) { return iv(NMAX(a.l, b.l), NMAX(a.h, b.h)); }
/* atan2 in (-pi, pi]: the whole [-pi, pi] over a box holding the origin or meeting the branch
   cut (x < 0, y < 0 <= y.h), else the hull of the corners (y's zeros taken as +0) */
static inline double ZP(double a) { return a == 0.0 ? 0.0 : a; }
static inline I I_atan2(I y, I x) {
  if ((x.l < 0 && y.l < 0 && y.h >= 0) || (x.l <= 0 && x.h >= 0 && y.l <= 0 && y.h >= 0))
    return iv(DN(-M_PI), UP(M_PI));
  double yl = ZP(y.l), yh = ZP(y.h);
  double c1 = atan2(yl, x.l), c2 = atan2(yl, x.h), c3 = atan2(yh, x.l), c4 = atan2(yh, x.h);
  return iv(DNk(NMIN(NMIN(c1, c2), NMIN(c3, c4)), 4), UPk(NMAX(NMAX(c1, c2), NMAX(c3, c4)), 4));
}
/* conditions on a box are three-valued: 0 certainly false, 1 undecided, 2 certainly true */
static inline int T_gt(I a, I b) { return a.l > b.h ? 2 : a.h <= b.l ? 0 : 1; }
static inline int T_ge(I a, I b) { return a.l >= b.h ? 2 : a.h < b.l ? 0 : 1; }
static inline int T_eq(I a, I b) {
  return (a.l == a.h && b.l == b.h && a.l == b.l) ? 2 : (a.h < b.l || b.h < a.l) ? 0 : 1;
}
static inline int T_and(int a, int b) { return a < b ? a : b; }
static inline int T_or(int a, int b) { return a > b ? a : b; }
/* a Piecewise: the hull of the branches after no certainly true condition whose own condition
   is not certainly false; the whole line where there is none (or a NaN) */
typedef struct { I v; int open; } PW;
static inline PW PW_start(void) { PW p; p.v = iv(INFINITY, -INFINITY); p.open = 1; return p; }
static inline PW PW_add(PW p, I v, int c) {
  if (p.open && c != 0) {
    if (v.l != v.l || v.h != v.h) v = iv(-INFINITY, INFINITY);
    p.v = iv(FMIN(p.v.l, v.l), FMAX(p.v.h, v.h));
  }
  if (c == 2) p.open = 0;
  return p;
}
static inline I PW_end(PW p) { return p.v.l <= p.v.h ? p.v : iv(-INFINITY, INFINITY); }
"""


class COps:
    """Interval operations that write C statements; values are C variable names.

    ``TYPE`` is the C type of the values and ``PREFIX`` that of the runtime's operations
    (complex intervals: `analyser.numerics.certify_c`)."""

    TYPE, PREFIX = "I", "I_"

    def __init__(self):
        self.lines: list[str] = []
        self.count = 0

    def _emit(self, expr: str) -> str:
        name = f"t{self.count}"
        self.count += 1
        self.lines.append(f"    {self.TYPE} {name} = {expr};")
        return name

    def _op(self, op: str, *args) -> str:
        return self._emit(f"{self.PREFIX}{op}({', '.join(map(str, args))})")

    def literal(self, interval: str) -> str:
        """The C value of a number, given as a real interval expression."""
        return interval

    def number(self, v: float, exact: bool) -> str:
        lit = float(v).hex()
        return self._emit(self.literal(f"iv({lit}, {lit})" if exact else f"iv(DN({lit}), UP({lit}))"))

    def add(self, a, b):
        return self._op("add", a, b)

    def mul(self, a, b):
        return self._op("mul", a, b)

    def scale(self, c, a):
        return self._op("scale", float(c).hex(), a)

    def pow(self, a, k):
        return self._op("pow", a, int(k))

    def sqrt(self, a):
        return self._op("sqrt", a)

    def recip(self, a):
        return self._op("recip", a)

    def func(self, name, a):
        return self._op(name, a)

    def atan2(self, y, x):
        return self._op("atan2", y, x)

    def min(self, a, b):
        return self._op("min", a, b)

    def max(self, a, b):
        return self._op("max", a, b)

    # conditions: C ints 0 (false), 1 (undecided), 2 (true), as `analyser.numerics.interval`'s
    def _truth(self, expr: str) -> str:
        name = f"t{self.count}"
        self.count += 1
        self.lines.append(f"    int {name} = {expr};")
        return name

    def truth(self, v: int) -> str:
        return str(int(v))

    def compare(self, op: str, a, b) -> str:
        call = {">": f"T_gt({a}, {b})", ">=": f"T_ge({a}, {b})", "<": f"T_gt({b}, {a})",
                "<=": f"T_ge({b}, {a})", "==": f"T_eq({a}, {b})", "!=": f"2 - T_eq({a}, {b})"}[op]
        return self._truth(call)

    def both(self, a, b) -> str:
        return self._truth(f"T_and({a}, {b})")

    def either(self, a, b) -> str:
        return self._truth(f"T_or({a}, {b})")

    def negate(self, a) -> str:
        return self._truth(f"2 - {a}")

    def piecewise(self, branches) -> str:
        acc = "PW_start()"
        for value, cond in branches:
            name = f"t{self.count}"
            self.count += 1
            self.lines.append(f"    PW {name} = PW_add({acc}, {value}, {cond});")
            acc = name
        return self._emit(f"PW_end({acc})")


def _emit_plan(ops: COps, plan, env: dict) -> list[str]:
    replacements, reduced = plan
    env = dict(env)
    memo: dict = {}
    for sym, sub in replacements:
        env[sym] = walk(sub, env, memo, ops)
    return [walk(e, env, memo, ops) for e in reduced]


def source(f) -> str:
    """The C source of the interval function ``f`` (an `IntervalFunction`)."""
    k, m = len(f.symbols), len(f.exprs)
    ops = COps()
    box = {s: f"x{i}" for i, s in enumerate(f.symbols)}
    head = [f"    I x{i} = iv(lo[r * {k} + {i}], hi[r * {k} + {i}]);" for i in range(k)]
    tail = []
    if f.mean_value:   # the expressions and their gradients from one plan (`IntervalFunction.joint_plan`)
        both = _emit_plan(ops, f.joint_plan, box)
        outs, grads = both[:m], both[m:]
        head += [f"    double c{i} = 0.5 * (lo[r * {k} + {i}] + hi[r * {k} + {i}]);" for i in range(k)]
        head += [f"    I p{i} = iv(c{i}, c{i}); I d{i} = iv(DN(x{i}.l - c{i}), UP(x{i}.h - c{i}));" for i in range(k)]
        centre = _emit_plan(ops, f.plan, {s: f"p{i}" for i, s in enumerate(f.symbols)})
        rows = iter(range(m))
        mc = sum(f.centred)
        derivatives = []   # written when asked (clo != NULL): the centre values and the gradients
        for j in range(m):
            if not f.centred[j]:  # an output that may jump: the natural form alone
                tail.append(f"    olo[r * {m} + {j}] = {outs[j]}.l; ohi[r * {m} + {j}] = {outs[j]}.h;")
                continue
            row, acc = next(rows), centre[j]
            derivatives.append(f"      clo[r * {mc} + {row}] = {centre[j]}.l; chi[r * {mc} + {row}] = {centre[j]}.h;")
            for i in range(k):
                acc = ops.add(acc, ops.mul(grads[row * k + i], f"d{i}"))
                at = f"(r * {mc} + {row}) * {k} + {i}"
                derivatives.append(f"      glo[{at}] = {grads[row * k + i]}.l; ghi[{at}] = {grads[row * k + i]}.h;")
            tail.append(f"    olo[r * {m} + {j}] = FMAX({outs[j]}.l, {acc}.l);"
                        f" ohi[r * {m} + {j}] = FMIN({outs[j]}.h, {acc}.h);")
        tail += ["    if (clo) {", *derivatives, "    }"]
    else:
        outs = _emit_plan(ops, f.plan, box)
        tail = [f"    olo[r * {m} + {j}] = {outs[j]}.l; ohi[r * {m} + {j}] = {outs[j]}.h;" for j in range(m)]
    body = "\n".join(head + ops.lines + tail)
    return (RUNTIME + "\nint enclose(const double* lo, const double* hi, double* olo, double* ohi,"
            " double* clo, double* chi, double* glo, double* ghi, long long n, int nthreads) {\n  long long r;\n"
            "  #pragma omp parallel for num_threads(nthreads) schedule(static)\n"
            f"  for (r = 0; r < n; ++r) {{\n{body}\n  }}\n  return 0;\n}}\n")


def compile_intervals(f, key: str | None = None):
    """A callable (lo, hi) -> (out_lo, out_hi) running ``f`` compiled, or None without a compiler.

    With a ``key``, a cached library is loaded without writing the source (no symbolic work).
    """
    lib = compile_c(lambda: source(f), "intervals", key, optimise=GENERATED)
    if lib is None:
        return None
    fn = lib.enclose
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.c_void_p] * 8 + [ctypes.c_longlong, ctypes.c_int]
    m, mc, k = f.n_out, sum(f.centred), len(f.symbols)

    def call(lo: np.ndarray, hi: np.ndarray, derivatives: bool = False):
        """(olo, ohi); with ``derivatives`` (centred outputs only), also the centre values
        (N, mc) and the gradients (N, mc, k), each as (lo, hi)."""
        n = len(lo)
        olo, ohi = np.empty((n, m)), np.empty((n, m))
        d = [np.empty((n, mc)), np.empty((n, mc)), np.empty((n, mc, k)), np.empty((n, mc, k))] if derivatives else []
        fn(lo.ctypes.data, hi.ctypes.data, olo.ctypes.data, ohi.ctypes.data, *(a.ctypes.data for a in d),
           *([None] * (4 - len(d))), n, threads() if n >= 4096 else 1)
        return (olo, ohi, *d) if derivatives else (olo, ohi)

    call.lib = lib  # keep the library loaded with the callable
    return call
