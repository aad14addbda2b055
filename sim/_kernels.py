"""Numba kernels of the Hertzian chain simulator (private; raw float64 arrays, SI units).

Boundary
--------
Everything here is ``@njit(cache=True)``, takes and returns plain float64 / int64 arrays and
scalars in SI units, allocates only scratch arrays outside the time loop, does no I/O and keeps no
state between calls.  The public layer (:mod:`sim.simulate`, :mod:`sim.result`) validates every
input; these functions trust their arguments.

Padded layout
-------------
A chain of ``K`` moving bodies (the striker, if any, is body 1, then the beads) is stored in
arrays of length ``K + 2``: index 0 and ``K + 1`` are ghost bodies fixed at zero displacement and
velocity (the walls), indices ``1..K`` are the bodies.  Contact ``j`` (``0..K``) joins body ``j``
and body ``j + 1``; its compression is ``d_j = p[j] - p[j + 1] + off[j]`` and its force is
``beta[j] * d_j**1.5`` for ``d_j > 0``, else 0.  A missing wall has ``beta = 0`` (its force is
then zero whatever ``d``).  ``off`` holds a static overlap (precompression, > 0) or minus an
initial gap (< 0).  ``fext`` is a constant external force per body (precompression without a
wall), ``invm`` the inverse masses (0 for ghosts).  Body ``i`` feels
``(F_{i-1} - F_i + fext[i]) * invm[i]``.

Each force evaluation is one fused pass over the bodies: the force of the contact to the right
(branch-free ``d = max(d, 0)``, ``beta * d * sqrt(d)``, one square root per contact), the body's
acceleration from it and the force carried from the left, and the body's next-stage position,
written in place (both its contacts are already evaluated, so only read-ahead remains).  LLVM
vectorises this loop (the carried force is a first-order recurrence) into packed square roots.
Scratch arrays are allocated once per call, never in the time loop; fastmath is off. The power law's
vectorised exp/log (:func:`_powpos`) uses two LLVM intrinsics, ``llvm.fma`` (:func:`_fma`) and an empty inline asm
(:func:`_opaque`), each with a plain-Python twin that gives the same bits under ``NUMBA_DISABLE_JIT``.  With no
offsets and no external forces the integrators skip the bodies still exactly at rest ahead of the
wave (``track``), which changes no bit of the result.
"""

import math
import platform
from fractions import Fraction

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic, overload


@njit(cache=True, inline="always")
def _hertz(d, beta):
    """Hertz force ``beta * max(d, 0)**1.5`` (N), branch-free so that loops vectorise."""
    d = max(d, 0.0)
    return beta * d * math.sqrt(d)


@njit(cache=True)
def accelerations(p, beta, off, fext, invm, out):
    """Accelerations (m/s^2) of the padded bodies at padded positions ``p`` into ``out``."""
    k = p.shape[0] - 2
    fl = _hertz(p[0] - p[1] + off[0], beta[0])
    out[0] = 0.0
    for i in range(1, k + 1):
        fr = _hertz(p[i] - p[i + 1] + off[i], beta[i])
        out[i] = (fl - fr + fext[i]) * invm[i]
        fl = fr
    out[k + 1] = 0.0


_BLOCK = 512  # samples buffered per block before the transposed write into (K, n_t) outputs


@njit(cache=True)
def _store(u, v, buf_u, buf_v, out_u, out_v, col0, s, n_samples):
    """Buffer sample ``s`` (state u, v) and flush full blocks into columns of ``out_u``, ``out_v``.

    Outputs are (K, n_t) with time last: writing one column per sample is strided, so samples are
    gathered in (BLOCK, K) buffers and written row-wise, one block at a time.
    """
    k = u.shape[0] - 2
    b = s % _BLOCK
    for i in range(k):
        buf_u[b, i] = u[i + 1]
        buf_v[b, i] = v[i + 1]
    if b == _BLOCK - 1 or s == n_samples - 1:
        start = s - b
        for i in range(k):
            for r in range(b + 1):
                out_u[i, col0 + start + r] = buf_u[r, i]
                out_v[i, col0 + start + r] = buf_v[r, i]


@njit(cache=True)
def _front(u, v, lo, hi):
    """Last body index in ``lo..hi`` with nonzero u or v (``lo - 1`` if none)."""
    for i in range(hi, lo - 1, -1):
        if u[i] != 0.0 or v[i] != 0.0:
            return i
    return lo - 1


@njit(cache=True)
def _start_front(u, v, off, fext, track):
    """Initial motion front: with ``track`` the last moving body, else the last body."""
    k = u.shape[0] - 2
    if not track:
        return k
    return _front(u, v, 1, k)


# Static-front tracking: ahead of the wave, bodies sit exactly at u = v = 0 and feel exactly zero
# force (when no offsets or external forces exist). A disturbance travels at most one body per
# force evaluation, so processing bodies 1..front+5 each step gives bit-identical results.
_AHEAD = 5


@njit(cache=True)
def run_rk4(u, v, beta, off, fext, invm, h, n_sub, n_samples, out_u, out_v, col0, track):
    """Classical RK4 on u'' = a(u), ``n_samples`` samples of ``n_sub`` steps of ``h`` (s).

    For a position-only force the four stages need only positions::

        p1 = u,  p2 = u + h/2 v,  p3 = p2 + h^2/4 a1,  p4 = u + h v + h^2/2 a2
        u += h v + h^2/6 (a1 + a2 + a3);  v += h/6 (a1 + 2 a2 + 2 a3 + a4)

    which is exactly the classical RK4 applied to (u, v).  ``u``, ``v`` (padded) are advanced
    in place; the state after sample ``s`` goes to column ``col0 + s`` of ``out_u``, ``out_v``.
    ``track`` enables static-front tracking (only valid without offsets and external forces).
    """
    k = u.shape[0] - 2
    buf_u = np.empty((_BLOCK, k))
    buf_v = np.empty((_BLOCK, k))
    p = u.copy()
    q = np.zeros_like(u)
    au = np.zeros_like(u)
    av = np.zeros_like(u)
    hh = 0.5 * h
    h2_4 = 0.25 * h * h
    h2_2 = 0.5 * h * h
    h2_6 = h * h / 6.0
    h_6 = h / 6.0
    front = _start_front(u, v, off, fext, track)
    for s in range(n_samples):
        for _ in range(n_sub):
            hi = min(k, front + _AHEAD)
            # force loop repeated per stage on purpose: fused with the stage update it runs at sqrt speed (DESIGN.md)
            fl = _hertz(p[0] - p[1] + off[0], beta[0])
            for i in range(1, hi + 1):
                fr = _hertz(p[i] - p[i + 1] + off[i], beta[i])
                a = (fl - fr + fext[i]) * invm[i]
                fl = fr
                au[i] = a
                p[i] = u[i] + hh * v[i]
            fl = _hertz(p[0] - p[1] + off[0], beta[0])
            for i in range(1, hi + 1):
                fr = _hertz(p[i] - p[i + 1] + off[i], beta[i])
                a = (fl - fr + fext[i]) * invm[i]
                fl = fr
                p[i] = p[i] + h2_4 * au[i]
                q[i] = u[i] + h * v[i] + h2_2 * a
                av[i] = au[i] + 2.0 * a  # a1 + 2 a2
                au[i] += a
            fl = _hertz(p[0] - p[1] + off[0], beta[0])
            for i in range(1, hi + 1):
                fr = _hertz(p[i] - p[i + 1] + off[i], beta[i])
                a = (fl - fr + fext[i]) * invm[i]
                fl = fr
                p[i] = q[i]
                au[i] += a
                av[i] += 2.0 * a
            fl = _hertz(p[0] - p[1] + off[0], beta[0])
            for i in range(1, hi + 1):
                fr = _hertz(p[i] - p[i + 1] + off[i], beta[i])
                a = (fl - fr + fext[i]) * invm[i]
                fl = fr
                un = u[i] + h * v[i] + h2_6 * au[i]
                v[i] = v[i] + h_6 * (av[i] + a)
                u[i] = un
                p[i] = un
            if front < k:
                front = max(front, _front(u, v, front + 1, hi))
        _store(u, v, buf_u, buf_v, out_u, out_v, col0, s, n_samples)


# Dormand, El-Mikkawy & Prince (1987) RKN4(3)4FM, first same as last: 3 force evaluations a step.
_C2 = 0.25
_C3 = 0.7
_A21 = 1.0 / 32.0
_A31 = 7.0 / 1000.0
_A32 = 119.0 / 500.0
_BB1 = 1.0 / 14.0
_BB2 = 8.0 / 27.0
_BB3 = 25.0 / 189.0
_B1 = 1.0 / 14.0
_B2 = 32.0 / 81.0
_B3 = 250.0 / 567.0
_B4 = 5.0 / 54.0


@njit(cache=True)
def run_rkn4(u, v, beta, off, fext, invm, h, n_sub, n_samples, out_u, out_v, col0, track):
    """Runge-Kutta-Nystrom RKN4(3)4FM (Dormand, El-Mikkawy, Prince 1987), FSAL, 3 evaluations/step.

    Stages (c = 0, 1/4, 7/10, 1)::

        p_i = u + c_i h v + h^2 sum_j abar_ij k_j,  k_i = a(p_i)
        u_new = p_4,  v_new = v + h sum_i b_i k_i,  k_1(next) = k_4

    Same in/out convention as :func:`run_rk4`.
    """
    k = u.shape[0] - 2
    buf_u = np.empty((_BLOCK, k))
    buf_v = np.empty((_BLOCK, k))
    p = u.copy()
    k1 = np.zeros_like(u)
    k2 = np.zeros_like(u)
    w = np.zeros_like(u)
    hsq = h * h
    accelerations(u, beta, off, fext, invm, k1)
    for i in range(1, k + 1):
        p[i] = u[i] + _C2 * h * v[i] + hsq * _A21 * k1[i]
    front = _start_front(u, v, off, fext, track)
    for s in range(n_samples):
        for _ in range(n_sub):
            hi = min(k, front + _AHEAD)
            # force loop repeated per stage on purpose: fused with the stage update it runs at sqrt speed (DESIGN.md)
            fl = _hertz(p[0] - p[1] + off[0], beta[0])
            for i in range(1, hi + 1):
                fr = _hertz(p[i] - p[i + 1] + off[i], beta[i])
                a = (fl - fr + fext[i]) * invm[i]
                fl = fr
                k2[i] = a
                p[i] = u[i] + _C3 * h * v[i] + hsq * (_A31 * k1[i] + _A32 * a)
            fl = _hertz(p[0] - p[1] + off[0], beta[0])
            for i in range(1, hi + 1):
                fr = _hertz(p[i] - p[i + 1] + off[i], beta[i])
                a = (fl - fr + fext[i]) * invm[i]
                fl = fr
                w[i] = _B1 * k1[i] + _B2 * k2[i] + _B3 * a
                un = u[i] + h * v[i] + hsq * (_BB1 * k1[i] + _BB2 * k2[i] + _BB3 * a)
                p[i] = un
                u[i] = un
            fl = _hertz(p[0] - p[1] + off[0], beta[0])
            for i in range(1, hi + 1):
                fr = _hertz(p[i] - p[i + 1] + off[i], beta[i])
                a = (fl - fr + fext[i]) * invm[i]
                fl = fr
                v[i] = v[i] + h * (w[i] + _B4 * a)
                k1[i] = a
                p[i] = u[i] + _C2 * h * v[i] + hsq * _A21 * a
            if front < k:
                front = max(front, _front(u, v, front + 1, hi))
        _store(u, v, buf_u, buf_v, out_u, out_v, col0, s, n_samples)


@njit(cache=True)
def run_verlet(u, v, beta, off, fext, invm, h, n_sub, n_samples, out_u, out_v, col0, track):
    """Velocity Verlet (kick-drift-kick), 1 force evaluation a step; same convention as run_rk4."""
    k = u.shape[0] - 2
    buf_u = np.empty((_BLOCK, k))
    buf_v = np.empty((_BLOCK, k))
    a = np.zeros_like(u)
    accelerations(u, beta, off, fext, invm, a)
    hh = 0.5 * h
    front = _start_front(u, v, off, fext, track)
    for s in range(n_samples):
        for _ in range(n_sub):
            hi = min(k, front + _AHEAD)
            # force loop repeated per stage on purpose: fused with the stage update it runs at sqrt speed (DESIGN.md)
            for i in range(1, hi + 1):
                v[i] += hh * a[i]
                u[i] += h * v[i]
            fl = _hertz(u[0] - u[1] + off[0], beta[0])
            for i in range(1, hi + 1):
                fr = _hertz(u[i] - u[i + 1] + off[i], beta[i])
                ai = (fl - fr + fext[i]) * invm[i]
                fl = fr
                a[i] = ai
                v[i] += hh * ai
            if front < k:
                front = max(front, _front(u, v, front + 1, hi))
        _store(u, v, buf_u, buf_v, out_u, out_v, col0, s, n_samples)


@njit(cache=True)
def _damped_rates(p, w, beta, off, c, fext, invm, out):
    """Accelerations with a dashpot ``c[j] * (w[j] - w[j+1])`` on closed contacts, clipped at 0."""
    k = p.shape[0] - 2
    d = p[0] - p[1] + off[0]
    fl = 0.0
    if d > 0.0:
        fl = beta[0] * d * math.sqrt(d) + c[0] * (w[0] - w[1])
        if fl < 0.0:
            fl = 0.0
    for i in range(1, k + 1):
        d = p[i] - p[i + 1] + off[i]
        fr = 0.0
        if d > 0.0:
            fr = beta[i] * d * math.sqrt(d) + c[i] * (w[i] - w[i + 1])
            if fr < 0.0:
                fr = 0.0
        out[i] = (fl - fr + fext[i]) * invm[i]
        fl = fr


@njit(cache=True)
def run_rk4_damped(u, v, beta, off, c, fext, invm, h, n_sub, n_samples, out_u, out_v, col0):
    """Classical RK4 on (u, v) with velocity-dependent contact damping (coefficients ``c``, N s/m)."""
    k = u.shape[0] - 2
    buf_u = np.empty((_BLOCK, k))
    buf_v = np.empty((_BLOCK, k))
    p = np.zeros_like(u)
    w = np.zeros_like(u)
    a1 = np.zeros_like(u)
    a2 = np.zeros_like(u)
    a3 = np.zeros_like(u)
    a4 = np.zeros_like(u)
    hh = 0.5 * h
    for s in range(n_samples):
        for _ in range(n_sub):
            _damped_rates(u, v, beta, off, c, fext, invm, a1)
            for i in range(1, k + 1):
                p[i] = u[i] + hh * v[i]
                w[i] = v[i] + hh * a1[i]
            _damped_rates(p, w, beta, off, c, fext, invm, a2)
            for i in range(1, k + 1):
                p[i] = u[i] + hh * w[i]
                w[i] = v[i] + hh * a2[i]
            _damped_rates(p, w, beta, off, c, fext, invm, a3)
            for i in range(1, k + 1):
                p[i] = u[i] + h * w[i]
                w[i] = v[i] + h * a3[i]
            _damped_rates(p, w, beta, off, c, fext, invm, a4)
            for i in range(1, k + 1):
                # k_u stages are v, v + h/2 a1, v + h/2 a2, v + h a3
                u[i] = u[i] + h * v[i] + h * h / 6.0 * (a1[i] + a2[i] + a3[i])
                v[i] = v[i] + h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
        _store(u, v, buf_u, buf_v, out_u, out_v, col0, s, n_samples)


@njit(cache=True)
def total_energy(su, sv, m, beta, off, fext, e_static, out):
    """Total mechanical energy (J) of stored samples, Neumaier-compensated sums.

    ``su``, ``sv`` are (K, n_t) samples of the K bodies (unpadded), ``m`` (K,) masses,
    ``beta``, ``off`` (K+1,) padded contacts, ``fext`` (K,) external forces.  Each contact
    counts its full potential ``2/5 beta d**2.5``; ``-fext . u`` is the external-force
    potential; ``e_static`` (the potential at u = 0) is subtracted.
    """
    k = su.shape[0]
    nt = su.shape[1]
    comp = np.zeros(nt)
    for t in range(nt):
        out[t] = -e_static
    for j in range(k + 1):  # contact j and then body j: rows are read contiguously
        for t in range(nt):
            left = su[j - 1, t] if j > 0 else 0.0
            right = su[j, t] if j < k else 0.0
            d = max(left - right + off[j], 0.0)
            x = 0.4 * beta[j] * d * d * math.sqrt(d)
            if j < k:
                x += 0.5 * m[j] * sv[j, t] * sv[j, t] - fext[j] * su[j, t]
            tot = out[t]
            y = tot + x
            if abs(tot) >= abs(x):
                comp[t] += (tot - y) + x
            else:
                comp[t] += (x - y) + tot
            out[t] = y
    for t in range(nt):
        out[t] += comp[t]


# Dissipative contact laws: integer codes of :data:`sim.dissipation.LAWS`, in that order (sim._laws).
from ._laws import LAW_DASHPOT, LAW_HC, LAW_HYSTERETIC, LAW_KK, LAW_NONE, LAW_POWER  # noqa: E402

_POWER_QUARTER = 100  # kernel-private variant of LAW_POWER: p = q4 / 4, q4 in 1..16 (|d'|^p from products and sqrt)


# |x|^p for any p, vectorisable (the power law off the quarter exponents): 2^(p log2 x), log2 x = e + log2 m from
# the bits of x, log m by fdlibm's log kernel (Lg1..Lg7), 2^r (|r| <= 1/2) as exp(r ln 2) by its Taylor polynomial to
# degree 13 (Estrin's scheme), 2^k built from bits; only adds, multiplies, one division, compares and selects, so
# LLVM packs it like the square roots (libm's pow is a scalar call). Within 4 ulp of pow
# (tests/test_sim_dissipation.py). Its constants come through _opaque (_pow_constants): 140 instructions a
# 4-lane vector instead of 168.
_LN2 = 0.6931471805599453
_INV_LN2 = 1.4426950408889634
_MAGIC = 6755399441055744.0           # 1.5 * 2^52: (y + MAGIC) - MAGIC is y rounded to an integer, |y| < 2^51
_TINY = 2.0 ** -1000                  # below it (subnormals), x is scaled by 2^64 first
_LG1 = 6.666666666666735130e-01
_LG2 = 3.999999999940941908e-01
_LG3 = 2.857142874366239149e-01
_LG4 = 2.222219843214978396e-01
_LG5 = 1.818357216161805012e-01
_LG6 = 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
_E2, _E3, _E4, _E5, _E6, _E7, _E8, _E9, _E10, _E11, _E12, _E13 = (1.0 / math.factorial(n) for n in range(2, 14))


def _fma(a, b, c):
    """``a * b + c`` rounded once (N.B. plain Python: exact through fractions; compiled: ``llvm.fma``, one
    instruction on x86-64 with FMA3, else libm's correctly rounded ``fma``)."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


@intrinsic
def _llvm_fma(typingctx, a, b, c):
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        f64 = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [f64], ir.FunctionType(f64, [f64, f64, f64]))
        return builder.call(fn, args)

    return sig, codegen


@overload(_fma, inline="always")
def _fma_compiled(a, b, c):
    return lambda a, b, c: _llvm_fma(a, b, c)


def _opaque(x):
    """``x``, hidden from the optimiser in compiled code (an empty inline asm): a loop-invariant value it cannot
    fold back into a constant, so a loop short of registers reloads it from the stack, one operand, instead of
    rebuilding it from the constant pool (two instructions)."""
    return x


@intrinsic
def _llvm_opaque(typingctx, x):
    sig = types.float64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.asm(ir.FunctionType(ir.DoubleType(), [ir.DoubleType()]), "", "=x,0", args, False)

    return sig, codegen


@intrinsic
def _llvm_opaque_int(typingctx, x):
    sig = types.int64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.asm(ir.FunctionType(ir.IntType(64), [ir.IntType(64)]), "", "=r,0", args, False)

    return sig, codegen


@overload(_opaque, inline="always")
def _opaque_compiled(x):
    if platform.machine().lower() not in ("x86_64", "amd64"):   # the register constraints are x86's; elsewhere a no-op
        return lambda x: x
    if isinstance(x, types.Integer):
        return lambda x: _llvm_opaque_int(x)
    return lambda x: _llvm_opaque(x)


@njit(cache=True, inline="always")
def _pow_constants():
    """The constants of :func:`_powpos`, made once per kernel call (:func:`_opaque`)."""
    return (_opaque(_LG1), _opaque(_LG2), _opaque(_LG3), _opaque(_LG4), _opaque(_LG5), _opaque(_LG6), _opaque(_LG7),
            _opaque(_E2), _opaque(_E3), _opaque(_E4), _opaque(_E5), _opaque(_E6), _opaque(_E7), _opaque(_E8),
            _opaque(_E9), _opaque(_E10), _opaque(_E11), _opaque(_E12), _opaque(_E13), _opaque(_MAGIC), _opaque(_LN2),
            _opaque(_TINY), _opaque(18446744073709551616.0), _opaque(1.4142135623730951), _opaque(4503599627371519.0),
            _opaque(2000.0), _opaque(0x000FFFFFFFFFFFFF), _opaque(0x3FF0000000000000), _opaque(0x4330000000000000))


@njit(cache=True, inline="always")
def _bits(x):
    """The IEEE-754 bits of float64 ``x`` as int64 (a bit cast)."""
    return np.float64(x).view(np.int64)


@njit(cache=True, inline="always")
def _from_bits(b):
    """The float64 whose bits are int64 ``b``."""
    return np.int64(b).view(np.float64)


@njit(cache=True, inline="always")
def _exp2i(kf):
    """``2^k`` for an integer-valued float ``kf`` in -1022..1023, built from its exponent bits."""
    return _from_bits((_bits(kf + _MAGIC) - _bits(_MAGIC) + 1023) << 52)


@njit(cache=True, inline="always")
def _powpos(x, ph, pl, pln2, c):
    """``x^p`` (x > 0 finite, p > 0), branch-free: ``ph + pl = p`` with ``ph`` p rounded to float32 (so ``ph e`` is
    exact for every binary exponent e), ``pln2 = p / ln 2``, ``c`` from :func:`_pow_constants`. The caller's error
    model must be numpy's (the one division, by 2 + f in 1.7..2.5, then has no zero check in the way of the
    vectoriser)."""
    (lg1, lg2, lg3, lg4, lg5, lg6, lg7, e2, e3, e4, e5, e6, e7, e8, e9, e10, e11, e12, e13, magic, ln2, tiny, two64,
     sqrt2, bias, kmax, mmask, one_bits, exp_bits) = c
    small = x < tiny
    b = _bits(x * (two64 if small else 1.0))
    m = _from_bits((b & mmask) | one_bits)                               # mantissa in [1, 2)
    big = m > sqrt2
    m = m * (0.5 if big else 1.0)                                        # in [sqrt(1/2), sqrt(2)]
    e = (_from_bits(((b >> 52) & 0x7FF) + exp_bits) - bias
         + ((1.0 if big else 0.0) - (64.0 if small else 0.0)))          # x = m 2^e, bias = 2^52 + 1023
    f = m - 1.0
    hfsq = 0.5 * f * f
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * _fma(w, _fma(w, lg6, lg4), lg2)
    t2 = z * _fma(w, _fma(w, _fma(w, lg7, lg5), lg3), lg1)
    lnm = f - (hfsq - s * (hfsq + (t1 + t2)))                            # ln m, |.| <= ln(2)/2
    a = ph * e                                                           # p log2 x = a + (pl e + p log2 m)
    ka = (a + magic) - magic
    r2 = (a - ka) + (pl * e + pln2 * lnm)
    k2 = (r2 + magic) - magic
    kf = min(max(ka + k2, -kmax), kmax)                                  # beyond: 0 or inf either way
    k1 = (0.5 * kf - 0.25 + magic) - magic                               # floor(kf / 2): 2^k = 2^k1 2^(k - k1)
    y = (r2 - k2) * ln2                                                  # |y| <= ln(2)/2
    y2 = y * y
    y4 = y2 * y2
    ex = _fma(y4 * y4, _fma(y4, _fma(e13, y, e12), _fma(y2, _fma(e11, y, e10), _fma(e9, y, e8))),
              _fma(y4, _fma(y2, _fma(e7, y, e6), _fma(e5, y, e4)), _fma(y2, _fma(e3, y, e2), 1.0 + y)))
    return ex * _exp2i(k1) * _exp2i(kf - k1)


@njit(cache=True, error_model="numpy")  # no zero check on _powpos's division (by 1.7..2.5): the loop vectorises
def _rate_powers(x, y, off, hi, ph, pl, pln2, c, out):
    """``out[j] = |d'_j|^p`` on the closed contacts ``0..hi`` with ``d'_j != 0``, else 0 (positions ``x``, velocities
    ``y``, padded): the power law's one transcendental, in a loop of its own (it packs there; inside the force loop
    its many constants and long dependency chains would crowd the registers), and a function of its own, compiled
    once (not inlined four times into every law's kernel: that doubled the cold compile time)."""
    for j in range(hi + 1):
        dd = y[j] - y[j + 1]
        on = (x[j] - x[j + 1] + off[j] > 0.0) & (dd != 0.0)
        out[j] = _powpos(abs(dd) if on else 1.0, ph, pl, pln2, c) * (1.0 if on else 0.0)


@njit(cache=True, inline="always")
def _lossy(d, dd, beta, clin, kkk, khc, khy, unl, law, xp, q1, q2, q4, h2, h1):
    """Contact force (N, >= 0) and dissipated power (W) of one contact, branch-free (the loops vectorise).

    ``d`` compression (m), ``dd`` its rate (m/s, > 0 approaching); ``law`` is a compile-time constant in each
    kernel (the other laws' branches fold away). The non-conservative part: dashpot ``clin d'``; Kuwabara-Kono
    ``clin d^0.5 d'`` (``clin = kkk beta``); Hunt-Crossley ``khc beta d^1.5 d'``; power ``clin |d'|^p sign(d')``; hysteretic
    ``-unl beta d^1.5`` (``unl = khy`` on an unloading step, else 0). It acts only while ``d > 0``: the Kuwabara-Kono,
    Hunt-Crossley and hysteretic terms vanish with ``d^0.5`` there by themselves, the dashpot and power terms are
    masked. The total is clipped at zero; the power is ``(F - F_hertz) d'``: the non-conservative part of the force
    times the compression rate.

    ``_POWER_QUARTER`` (``p = n/4``): ``|d'|^p = x^n4 * sqrt(x)^h2 * x^(h1/4)`` with the loop-invariant flags
    ``q1 = n4 & 1``, ``q2 = n4 & 2``, ``q4 = n4 == 4`` (``n4 = q4 // 4``), ``h2 = q4 % 4 >= 2``, ``h1 = q4`` odd,
    as selects (the same products, in the same order, as a loop of multiplications); ``LAW_POWER`` (any p) takes
    ``xp = |d'|^p``, made for every contact by :func:`_rate_powers` before the stage's force loop.
    """
    dp = max(d, 0.0)
    s = math.sqrt(dp)
    fe = beta * dp * s
    if law == LAW_DASHPOT:
        f = max(fe + clin * dd, 0.0) * (1.0 if d > 0.0 else 0.0)  # this form vectorises; a ternary around max not
    elif law == LAW_KK:
        f = max(fe + clin * s * dd, 0.0)  # clin = kkk beta (the same product, made once per contact)
    elif law == LAW_HC:
        f = max(fe + khc * fe * dd, 0.0)
    elif law == LAW_HYSTERETIC:
        f = max(fe - unl * fe, 0.0)
    elif law == _POWER_QUARTER:
        x = abs(dd)
        x2 = x * x
        xi = ((x2 * x) * x) if q4 else ((x if q1 else 1.0) * (x2 if q2 else 1.0))
        s2 = math.sqrt(x)
        frac = (s2 if h2 else 1.0) * (math.sqrt(s2) if h1 else 1.0)
        f = max(fe + clin * math.copysign(xi * frac, dd), 0.0) * (1.0 if d > 0.0 else 0.0)
    elif law == LAW_POWER:
        f = max(fe + clin * math.copysign(xp, dd), 0.0) * (1.0 if d > 0.0 else 0.0)  # xp = |d'|^p (_rate_powers)
    else:
        f = fe
    return f, (f - fe) * dd


@njit(cache=True, inline="always")
def _rk4_lossy(u, v, work, beta, off, clin, kkk, khc, khy, law, pw, q4, g, gm, fext, invm, h, n_sub, n_samples,
               out_u, out_v, out_w, col0, track):
    """Classical RK4 on (u, v, W) with a dissipative contact law and on-site drag.

    The law's non-conservative force on a closed contact (:func:`_lossy`) is
    ``clin[j] r + (kkk beta_j d^0.5 + khc beta_j d^1.5) d' - unl_j beta_j d^1.5``: the dashpot is ``clin = c``;
    Kuwabara-Kono ``kkk = 3/2 A`` (passed as ``clin = kkk beta``, ``r = d^0.5 d'``); Hunt-Crossley ``khc = 3/2 alpha``; the power law ``clin = gamma`` with
    ``r = |d'|^pw sign(d')`` (``q4 = 4 pw`` for the quarter exponents); the hysteretic law ``khy = 1 - eps``.
    ``clin`` (K+1,) is 0 on a missing wall. ``g`` (K+2,) are drag rates 1/tau (1/s) and ``gm = m g`` (kg/s) per
    body: body ``i`` feels ``(F_{i-1} - F_i + fext_i) / m_i - g_i v_i``; ``g = gm = None`` is no drag (a separate
    compiled specialisation: the drag terms fold away).

    The dissipated work is a third state integrated with the same four stages, per contact (``work``, (K+1,),
    J, advanced in place, ``h/6, h/3, h/3, h/6`` times each stage's power added as the stage is evaluated, so no
    stage array; body ``i``'s drag is booked on contact ``i``):
    ``W' = sum_j (F_j - F_hertz,j) d'_j + sum_i m_i g_i v_i^2``, so ``E_mech + W`` is conserved to the
    integrator's accuracy; ``out_w[col0 + s]`` receives ``sum(work)`` after sample ``s``. The stages are those
    of :func:`run_rk4_damped`, with the same floating-point operations for the dashpot (no drag)::

        k1 = f(u, v);  k2 = f(u + h/2 v, v + h/2 a1);  k3 = f(u + h/2 v2, v + h/2 a2);  k4 = f(u + h v3, v + h a3)

    The hysteretic law decides loading or unloading once per step, from ``d'`` at the step's start
    (``unl_j = khy`` unloading, else 0), so that
    no force jumps inside a step (a jump of (1 - eps) F inside a step costs RK4 its order and the ledger
    ~1e-7 of E0 on the paper's chain); the switch lags the turning point by less than one step.
    """
    k = u.shape[0] - 2
    buf_u = np.empty((_BLOCK, k))
    buf_v = np.empty((_BLOCK, k))
    p = u.copy()
    w = v.copy()
    au = np.zeros_like(u)
    av = np.zeros_like(u)
    unl = np.zeros(k + 1)
    xpw = np.zeros(k + 1)               # |d'|^p per contact (power law, any p)
    hh = 0.5 * h
    h2_6 = h * h / 6.0
    h_6 = h / 6.0
    h_3 = h / 3.0
    ph = np.float64(np.float32(pw))     # p = ph + pl (exact), ph with 24 significant bits (_powpos)
    pl = pw - ph
    pln2 = pw * _INV_LN2
    pc = _pow_constants()
    n4 = q4 // 4
    q1 = (n4 & 1) != 0
    q2 = (n4 & 2) != 0
    qq = n4 == 4
    h2 = q4 % 4 >= 2
    h1 = q4 % 2 == 1
    front = _start_front(u, v, off, fext, track)
    for s in range(n_samples):
        for _ in range(n_sub):
            hi = min(k, front + _AHEAD)
            # force loops repeated per stage on purpose, fused with the stage updates (as run_rk4)
            # stage 1 at (u, v); the hysteretic branch of each contact is frozen for the step here
            if law == LAW_POWER:
                _rate_powers(u, v, off, hi, ph, pl, pln2, pc, xpw)
            dd = v[0] - v[1]
            if law == LAW_HYSTERETIC:
                unl[0] = khy if dd < 0.0 else 0.0
            fl, pj = _lossy(u[0] - u[1] + off[0], dd, beta[0], clin[0], kkk, khc, khy, unl[0],
                            law, xpw[0], q1, q2, qq, h2, h1)
            work[0] += h_6 * pj
            for i in range(1, hi + 1):
                dd = v[i] - v[i + 1]
                if law == LAW_HYSTERETIC:
                    unl[i] = khy if dd < 0.0 else 0.0
                fr, pj = _lossy(u[i] - u[i + 1] + off[i], dd, beta[i], clin[i], kkk, khc, khy, unl[i],
                                law, xpw[i], q1, q2, qq, h2, h1)
                a = (fl - fr + fext[i]) * invm[i]
                if g is not None:
                    a -= g[i] * v[i]
                    pj += gm[i] * v[i] * v[i]
                fl = fr
                work[i] += h_6 * pj
                au[i] = a  # a1 (av = a1 + 2 a2 is formed in stage 2)
                p[i] = u[i] + hh * v[i]
                w[i] = v[i] + hh * a
            # stage 2 at (u + h/2 v, v + h/2 a1)
            if law == LAW_POWER:
                _rate_powers(p, w, off, hi, ph, pl, pln2, pc, xpw)
            fl, pj = _lossy(p[0] - p[1] + off[0], w[0] - w[1], beta[0], clin[0], kkk, khc, khy, unl[0],
                            law, xpw[0], q1, q2, qq, h2, h1)
            work[0] += h_3 * pj
            for i in range(1, hi + 1):
                fr, pj = _lossy(p[i] - p[i + 1] + off[i], w[i] - w[i + 1], beta[i], clin[i], kkk, khc, khy, unl[i],
                                law, xpw[i], q1, q2, qq, h2, h1)
                a = (fl - fr + fext[i]) * invm[i]
                if g is not None:
                    a -= g[i] * w[i]
                    pj += gm[i] * w[i] * w[i]
                fl = fr
                work[i] += h_3 * pj
                av[i] = au[i] + 2.0 * a
                au[i] += a
                p[i] = u[i] + hh * w[i]
                w[i] = v[i] + hh * a
            # stage 3 at (u + h/2 v2, v + h/2 a2)
            if law == LAW_POWER:
                _rate_powers(p, w, off, hi, ph, pl, pln2, pc, xpw)
            fl, pj = _lossy(p[0] - p[1] + off[0], w[0] - w[1], beta[0], clin[0], kkk, khc, khy, unl[0],
                            law, xpw[0], q1, q2, qq, h2, h1)
            work[0] += h_3 * pj
            for i in range(1, hi + 1):
                fr, pj = _lossy(p[i] - p[i + 1] + off[i], w[i] - w[i + 1], beta[i], clin[i], kkk, khc, khy, unl[i],
                                law, xpw[i], q1, q2, qq, h2, h1)
                a = (fl - fr + fext[i]) * invm[i]
                if g is not None:
                    a -= g[i] * w[i]
                    pj += gm[i] * w[i] * w[i]
                fl = fr
                work[i] += h_3 * pj
                au[i] += a
                av[i] += 2.0 * a
                p[i] = u[i] + h * w[i]
                w[i] = v[i] + h * a
            # stage 4 at (u + h v3, v + h a3), then the step
            if law == LAW_POWER:
                _rate_powers(p, w, off, hi, ph, pl, pln2, pc, xpw)
            fl, pj = _lossy(p[0] - p[1] + off[0], w[0] - w[1], beta[0], clin[0], kkk, khc, khy, unl[0],
                            law, xpw[0], q1, q2, qq, h2, h1)
            work[0] += h_6 * pj
            for i in range(1, hi + 1):
                fr, pj = _lossy(p[i] - p[i + 1] + off[i], w[i] - w[i + 1], beta[i], clin[i], kkk, khc, khy, unl[i],
                                law, xpw[i], q1, q2, qq, h2, h1)
                a = (fl - fr + fext[i]) * invm[i]
                if g is not None:
                    a -= g[i] * w[i]
                    pj += gm[i] * w[i] * w[i]
                fl = fr
                work[i] += h_6 * pj
                u[i] = u[i] + h * v[i] + h2_6 * au[i]
                v[i] = v[i] + h_6 * (av[i] + a)
            if front < k:
                front = max(front, _front(u, v, front + 1, hi))
        _store(u, v, buf_u, buf_v, out_u, out_v, col0, s, n_samples)
        tot = 0.0
        for j in range(min(k, front + _AHEAD) + 1):  # contacts ahead have never moved: their work is exactly 0
            tot += work[j]
        out_w[col0 + s] = tot


# One compiled kernel per law (the law a constant: no law branch in the loops, each vectorises like run_rk4), each
# with two specialisations, compiled and cached on first use: drag arrays ``g``, ``gm`` or None (no drag terms).
# Same arguments for all: (u, v, work, beta, off, clin, kkk, khc, khy, pw, q4, g, gm, fext, invm, h, n_sub,
# n_samples, out_u, out_v, out_w, col0, track); see _rk4_lossy.
@njit(cache=True)
def run_rk4_dashpot(u, v, work, beta, off, clin, kkk, khc, khy, pw, q4, g, gm, fext, invm, h, n_sub, n_samples,
                    out_u, out_v, out_w, col0, track):
    """RK4 with the dashpot law (:func:`_rk4_lossy`)."""
    _rk4_lossy(u, v, work, beta, off, clin, kkk, khc, khy, LAW_DASHPOT, pw, q4, g, gm, fext, invm, h, n_sub,
               n_samples, out_u, out_v, out_w, col0, track)


@njit(cache=True)
def run_rk4_kk(u, v, work, beta, off, clin, kkk, khc, khy, pw, q4, g, gm, fext, invm, h, n_sub, n_samples,
               out_u, out_v, out_w, col0, track):
    """RK4 with the Kuwabara-Kono law (:func:`_rk4_lossy`)."""
    _rk4_lossy(u, v, work, beta, off, clin, kkk, khc, khy, LAW_KK, pw, q4, g, gm, fext, invm, h, n_sub,
               n_samples, out_u, out_v, out_w, col0, track)


@njit(cache=True)
def run_rk4_hc(u, v, work, beta, off, clin, kkk, khc, khy, pw, q4, g, gm, fext, invm, h, n_sub, n_samples,
               out_u, out_v, out_w, col0, track):
    """RK4 with the Hunt-Crossley law (:func:`_rk4_lossy`)."""
    _rk4_lossy(u, v, work, beta, off, clin, kkk, khc, khy, LAW_HC, pw, q4, g, gm, fext, invm, h, n_sub,
               n_samples, out_u, out_v, out_w, col0, track)


@njit(cache=True)
def run_rk4_power(u, v, work, beta, off, clin, kkk, khc, khy, pw, q4, g, gm, fext, invm, h, n_sub, n_samples,
                  out_u, out_v, out_w, col0, track):
    """RK4 with the power law, any exponent (:func:`_powpos` on the closed contacts, vectorised; :func:`_rk4_lossy`)."""
    _rk4_lossy(u, v, work, beta, off, clin, kkk, khc, khy, LAW_POWER, pw, q4, g, gm, fext, invm, h, n_sub,
               n_samples, out_u, out_v, out_w, col0, track)


@njit(cache=True)
def run_rk4_power_quarter(u, v, work, beta, off, clin, kkk, khc, khy, pw, q4, g, gm, fext, invm, h, n_sub,
                          n_samples, out_u, out_v, out_w, col0, track):
    """RK4 with the power law at ``p = q4 / 4`` (products and square roots, vectorised; :func:`_rk4_lossy`)."""
    _rk4_lossy(u, v, work, beta, off, clin, kkk, khc, khy, _POWER_QUARTER, pw, q4, g, gm, fext, invm, h, n_sub,
               n_samples, out_u, out_v, out_w, col0, track)


@njit(cache=True)
def run_rk4_hysteretic(u, v, work, beta, off, clin, kkk, khc, khy, pw, q4, g, gm, fext, invm, h, n_sub, n_samples,
                       out_u, out_v, out_w, col0, track):
    """RK4 with the hysteretic law (:func:`_rk4_lossy`)."""
    _rk4_lossy(u, v, work, beta, off, clin, kkk, khc, khy, LAW_HYSTERETIC, pw, q4, g, gm, fext, invm, h, n_sub,
               n_samples, out_u, out_v, out_w, col0, track)


@njit(cache=True)
def run_rk4_elastic(u, v, work, beta, off, clin, kkk, khc, khy, pw, q4, g, gm, fext, invm, h, n_sub, n_samples,
                    out_u, out_v, out_w, col0, track):
    """RK4 with elastic Hertz contacts and the work ledger (drag only; :func:`_rk4_lossy`)."""
    _rk4_lossy(u, v, work, beta, off, clin, kkk, khc, khy, LAW_NONE, pw, q4, g, gm, fext, invm, h, n_sub,
               n_samples, out_u, out_v, out_w, col0, track)


_LOSSY = {LAW_NONE: run_rk4_elastic, LAW_DASHPOT: run_rk4_dashpot, LAW_KK: run_rk4_kk, LAW_HC: run_rk4_hc,
          LAW_POWER: run_rk4_power, LAW_HYSTERETIC: run_rk4_hysteretic}


def lossy_kernel(law, q4=0):
    """The compiled RK4 kernel of a law code (``sim._laws``); the power law with ``q4 = 4 p > 0`` (a quarter
    exponent, :func:`sim.dissipation.kernel_arguments`) takes its vectorised quarter-exponent kernel."""
    if law == LAW_POWER and q4 > 0:
        return run_rk4_power_quarter
    return _LOSSY[law]
