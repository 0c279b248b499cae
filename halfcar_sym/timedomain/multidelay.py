"""Classical RK4 for linear systems with several constant delays, retarded or neutral.

    y'(t) = A0 y + sum_k A_k y(t - tau_k) + sum_k N_k y'(t - tau_k) + B u(t),
    u(t)  = sum_j F_j cos(w_j t + phi_j)

Method.  Incommensurate delays share no step, so a delayed value is read from
a dense output of the stored steps: the cubic Hermite interpolant of
``(y, y')`` at both ends of the step that holds ``t - tau_k`` (error O(h^4), so
with RK4 the global order stays 4; Bellen and Zennaro, *Numerical Methods for
Delay Differential Equations*, 2003, Thm. 4.2.1: order ``min(p, q + 1)`` for a
method of order ``p`` with a continuous extension of uniform order ``q``).  A
neutral term needs ``y'(t - tau_k)`` to the same order: it is the cubic
Hermite interpolant of ``(y', y'')``, with ``y''`` at the step ends from the
differentiated right-hand side.

The solution is not smooth at t = 0 (the history meets the equation there)
and the jump travels along the delays: ``y^(j+1)`` may jump at every sum of
``j`` delays.  The steps land on these breakpoints: for a retarded system on
the sums of at most ``ORDER`` delays (later jumps are in derivatives too
high to lower the order), for a neutral system on every sum up to ``t_end``
(there the jumps in ``y'`` never smooth out).  Their number is bounded
before any work (``MAX_BREAKPOINTS``).  Between two breakpoints the steps are
equal and at most ``max_step``, and ``max_step <= min tau_k``, so every
delayed argument lies in a step already taken.  At a breakpoint a delayed
value is one-sided: a stage at the start of a step reads the right limit, the
later stages the left one.

A step is linear in the state, the delayed values and the excitation: it is
written once (``_direct``) and, on a segment of many equal steps, applied as
the matrix it defines (one matrix-vector product per step, as
``integrate.step_matrix``).

Outputs ``z = Cy y + Cd y'`` with ``y'`` from the right-hand side (an
acceleration is never a difference quotient); ``int z^2 dt`` is summed by the
RK4 weights on the stage outputs, so the RMS has the method's order and does not
depend on the sample rate.  Samples between step ends use the cubic Hermite
interpolant of the current step.

Units: time s, angular frequency rad/s, phase rad; states and forces in the
caller's units.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from halfcar_sym.core import jit, limits
from halfcar_sym.core.errors import InputError, SizeLimitError
from halfcar_sym.timedomain.integrate import ORDER, STEP_FACTOR, Samples

#: Most breakpoints (propagated discontinuity times) one run may step onto.
MAX_BREAKPOINTS = 200_000
#: Most cosines in one excitation.
MAX_HARMONICS = 1000
#: Breakpoints closer than this, relative to ``t_end + max tau``, are one (sums that differ by rounding only).
MERGE_RELATIVE = 1e-12


@dataclass(frozen=True)
class Excitation:
    """``u(t) = sum_j force[j] cos(omega[j] t + phase[j])`` (input unit, rad/s, rad)."""

    force: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    def __post_init__(self) -> None:
        arrays = [np.atleast_1d(np.asarray(a, dtype=np.float64)).copy() for a in (self.force, self.omega, self.phase)]
        if arrays[2].size == 1 and arrays[0].size > 1:
            arrays[2] = np.full(arrays[0].size, arrays[2][0])
        if any(a.ndim != 1 or a.shape != arrays[0].shape for a in arrays):
            raise InputError("excitation: force, omega and phase must be 1-D and of one length")
        if arrays[0].size > MAX_HARMONICS:
            raise SizeLimitError(f"excitation: {arrays[0].size} cosines; at most {MAX_HARMONICS}")
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise InputError("excitation: force, omega and phase must be finite")
        for name, value in zip(("force", "omega", "phase"), arrays):
            object.__setattr__(self, name, value)

    @classmethod
    def cosine(cls, force: float, omega: float, phase: float = 0.0) -> Excitation:
        """One cosine ``force cos(omega t + phase)``."""
        return cls(np.array([force]), np.array([omega]), np.array([phase]))

    def at(self, t: np.ndarray | float) -> np.ndarray:
        """``u(t)`` at the times ``t`` (s)."""
        t = np.asarray(t, dtype=np.float64)
        return np.sum(self.force * np.cos(np.multiply.outer(t, self.omega) + self.phase), axis=-1)

    @property
    def max_omega(self) -> float:
        """The fastest angular frequency (rad/s; 0 for no cosine)."""
        return float(np.max(np.abs(self.omega))) if self.omega.size else 0.0


class DelayedRhs(NamedTuple):
    """``y' = A0 y + sum_k (Ad[k] y[cols](t - tau_k) + Nd[k] y'[cols](t - tau_k)) + B u``; ``neutral``: Nd != 0."""

    A0: np.ndarray  # (n, n)
    Ad: np.ndarray  # (nd, n, nc)
    Nd: np.ndarray  # (nd, n, nc)
    B: np.ndarray  # (n,)
    delays: np.ndarray  # (nd,) s, > 0
    neutral: bool


class Harmonics(NamedTuple):
    """The excitation's cosines, as ``Excitation``."""

    force: np.ndarray
    omega: np.ndarray
    phase: np.ndarray


class StepPlan(NamedTuple):
    """Segments from ``breaks[i - 1]`` (from 0 for ``i = 0``) to ``breaks[i]`` of ``counts[i]`` equal steps each.

    ``ring``: slots of the step memory (history and steps within the longest delay); ``eps`` (s): times
    this close are one instant.
    """

    breaks: np.ndarray
    counts: np.ndarray
    ring: int
    eps: float


class PastStart(NamedTuple):
    """The state at t = 0 and the history as pseudo-steps on the grid ``t`` (ending at 0).

    ``y``, ``f``, ``p``: value, first and second derivative of the delayed components at the grid times
    (``f[-1]`` the left derivative at 0).
    """

    y0: np.ndarray
    t: np.ndarray
    y: np.ndarray
    f: np.ndarray
    p: np.ndarray


class OutputRows(NamedTuple):
    """Outputs ``z = Cy y + Cd y'``."""

    Cy: np.ndarray
    Cd: np.ndarray


# The step is linear in its inputs, so it is written once, as the map ``w = step(v)`` (``_direct``), with
#   v = [y(t0), D(t0), D(t0 + h/2), D(t1), u(t0), u(t0 + h/2), u(t1) (, u'(t0), u'(t1): neutral)]
#   w = [y(t1), y'(t0+), y'(t1-), y''(t0+)[cols], y''(t1-)[cols], z_1, z_2, z_3, z_4]
# where D(s) holds the delayed components at s - tau_k (kinds: value, and for a neutral system y' and
# y''; kind-major, then delay, then component) and z_i are the outputs at the four stages.  A segment of
# many equal steps applies the map as a matrix (built by running ``_direct`` on the identity: one
# matrix-vector product per step, as ``integrate.step_matrix``); a short one runs ``_direct`` itself.
#
# Every array handed to a numba function, inlined or not, costs two reference-count updates per call; in
# the step loop these, not the arithmetic, set the time.  So the loop makes one call per step and one per
# sample, with few arrays: the memory of past steps is one array (``mem[slot]``: t0, t1, then blocks of the
# delayed components, ``MEM_*`` below), ``_past`` looks up all of a step's delayed values at once, and the
# matrix-vector product and the cosines are written into the loop.

#: Blocks of a memory slot after its two times, each one value per delayed component: y, y', y'' at t0 and t1.
MEM_Y0, MEM_F0, MEM_Y1, MEM_F1, MEM_P0, MEM_P1 = range(6)


@jit.inner
def _cosines(force, omega, phase, t, rate):
    """``u(t)`` (``rate`` false) or ``u'(t)`` of the sum of cosines."""
    u = 0.0
    for j in range(force.shape[0]):
        a = omega[j] * t + phase[j]
        u += -force[j] * omega[j] * math.sin(a) if rate else force[j] * math.cos(a)
    return u


@jit.inner
def _past(ptr, t0, t1, first, eps, lo, hi, delays, mem, neutral, v, off):
    """The delayed blocks ``D(t)`` for ``t`` = ``t0``, ``(t0 + t1)/2``, ``t1`` from block ``first`` on, into
    ``v[off + e * size]``: for every delay ``k`` the components at ``t - tau_k``, by cubic Hermite on the stored
    step that holds it (values from ``(y, y')``; when ``neutral`` also ``y'`` and ``y''`` from ``(y', y'')``).

    ``ptr[:, k]``: the step found last (its number, and its memory slot), moved on.  At a step boundary
    (within ``eps``) ``t0`` takes the step starting there (the right limit), the others the one ending there.
    """
    R, nd, nc = mem.shape[0], delays.shape[0], (mem.shape[1] - 2) // 6
    size = (3 if neutral else 1) * nd * nc
    for e in range(first, 3):
        t = t0 if e == 0 else (0.5 * (t0 + t1) if e == 1 else t1)
        side = -eps if e == 0 else eps
        for k in range(nd):
            s = t - delays[k]
            j, slot = ptr[0, k], ptr[1, k]
            while j < hi and s > mem[slot, 1] + side:
                j += 1
                slot = slot + 1 if slot + 1 < R else 0
            while j > lo and s <= mem[slot, 0] + side:
                j -= 1
                slot = slot - 1 if slot > 0 else R - 1
            ptr[0, k], ptr[1, k] = j, slot
            h = mem[slot, 1] - mem[slot, 0]
            th = min(max((s - mem[slot, 0]) / h, 0.0), 1.0)
            t2 = th * th
            t3 = t2 * th
            a, b, c, d = 2.0 * t3 - 3.0 * t2 + 1.0, (t3 - 2.0 * t2 + th) * h, 3.0 * t2 - 2.0 * t3, (t3 - t2) * h
            o = off + e * size + k * nc
            for r in range(nc):
                y0, f0 = mem[slot, 2 + MEM_Y0 * nc + r], mem[slot, 2 + MEM_F0 * nc + r]
                y1, f1 = mem[slot, 2 + MEM_Y1 * nc + r], mem[slot, 2 + MEM_F1 * nc + r]
                v[o + r] = a * y0 + b * f0 + c * y1 + d * f1
                if neutral:
                    p0, p1 = mem[slot, 2 + MEM_P0 * nc + r], mem[slot, 2 + MEM_P1 * nc + r]
                    v[o + nd * nc + r] = a * f0 + b * p0 + c * f1 + d * p1
                    v[o + 2 * nd * nc + r] = (6.0 * (t2 - th) / h * f0 + (3.0 * t2 - 4.0 * th + 1.0) * p0
                                              + 6.0 * (th - t2) / h * f1 + (3.0 * t2 - 2.0 * th) * p1)


@jit.inner
def _rhs(A0, Ad, Nd, B, y, v, oy, of, u, neutral, out):
    """``out = A0 y + sum_k (Ad[k] Dy_k + Nd[k] Df_k) + B u``, delayed values ``Dy`` at ``v[oy:]`` and slopes
    ``Df`` at ``v[of:]``; with ``(y', D y', D y'', u')`` for ``(y, Dy, Df, u)`` it is the derivative ``y''``."""
    n, nd, nc = y.shape[0], Ad.shape[0], Ad.shape[2]
    for r in range(n):
        acc = B[r] * u
        for q in range(n):
            acc += A0[r, q] * y[q]
        for k in range(nd):
            for q in range(nc):
                acc += Ad[k, r, q] * v[oy + k * nc + q]
            if neutral:
                for q in range(nc):
                    acc += Nd[k, r, q] * v[of + k * nc + q]
        out[r] = acc


@jit.kernel
def _outputs(Cy, Cd, y, f, out, off):
    """``out[off + j] = (Cy y + Cd f)[j]``."""
    for j in range(Cy.shape[0]):
        z = 0.0
        for q in range(y.shape[0]):
            z += Cy[j, q] * y[q] + Cd[j, q] * f[q]
        out[off + j] = z


@jit.inner
def _direct(v, w, h, A0, Ad, Nd, B, cols, Cy, Cd, neutral, S):
    """The RK4 step of length ``h`` as the map ``w = step(v)`` (layout above); ``S``: (8, n) scratch."""
    n, nd, nc, nz = A0.shape[0], Ad.shape[0], cols.shape[0], Cy.shape[0]
    size = (3 if neutral else 1) * nd * nc
    o0, om, oe, ou, oz = n, n + size, n + 2 * size, n + 3 * size, 3 * n + 2 * nc
    y, K1, K2, K3, K4, Y, F, P = S[0], S[1], S[2], S[3], S[4], S[5], S[6], S[7]
    for r in range(n):
        y[r] = v[r]
    _rhs(A0, Ad, Nd, B, y, v, o0, o0 + nd * nc, v[ou], neutral, K1)
    _outputs(Cy, Cd, y, K1, w, oz)
    for i in range(3):
        K, prev, c, o = (K2, K1, 0.5, om) if i == 0 else ((K3, K2, 0.5, om) if i == 1 else (K4, K3, 1.0, oe))
        for r in range(n):
            Y[r] = y[r] + c * h * prev[r]
        _rhs(A0, Ad, Nd, B, Y, v, o, o + nd * nc, v[ou + 1] if i < 2 else v[ou + 2], neutral, K)
        _outputs(Cy, Cd, Y, K, w, oz + (i + 1) * nz)
    for r in range(n):
        Y[r] = y[r] + h / 6.0 * (K1[r] + 2.0 * (K2[r] + K3[r]) + K4[r])
    _rhs(A0, Ad, Nd, B, Y, v, oe, oe + nd * nc, v[ou + 2], neutral, F)
    for r in range(n):
        w[r], w[n + r], w[2 * n + r] = Y[r], K1[r], F[r]
    for i in range(nc):
        w[3 * n + i], w[3 * n + nc + i] = 0.0, 0.0
    if neutral:  # y'' at both ends, from the differentiated right-hand side
        _rhs(A0, Ad, Nd, B, K1, v, o0 + nd * nc, o0 + 2 * nd * nc, v[ou + 3], neutral, P)
        _rhs(A0, Ad, Nd, B, F, v, oe + nd * nc, oe + 2 * nd * nc, v[ou + 4], neutral, K2)
        for i in range(nc):
            w[3 * n + i], w[3 * n + nc + i] = P[cols[i]], K2[cols[i]]


@jit.inner
def _build(MT, h, A0, Ad, Nd, B, cols, Cy, Cd, neutral, S):
    """``MT``: the transpose of the matrix of ``_direct`` for steps of length ``h``."""
    v, w = np.zeros(MT.shape[0]), np.zeros(MT.shape[1])
    for j in range(MT.shape[0]):
        v[j] = 1.0
        _direct(v, w, h, A0, Ad, Nd, B, cols, Cy, Cd, neutral, S)
        for r in range(w.shape[0]):
            MT[j, r] = w[r]
        v[j] = 0.0


@jit.inner
def _memory(t, y, f, p, ring):
    """The step memory with the history's pseudo-steps (grid ``t``) in slots ``0 .. H - 1``."""
    H, nc = t.shape[0] - 1, y.shape[1]
    mem = np.zeros((ring, 2 + 6 * nc))
    for i in range(H):
        mem[i, 0], mem[i, 1] = t[i], t[i + 1]
        for r in range(nc):
            for col, value in ((MEM_Y0, y[i, r]), (MEM_F0, f[i, r]), (MEM_Y1, y[i + 1, r]),
                               (MEM_F1, f[i + 1, r]), (MEM_P0, p[i, r]), (MEM_P1, p[i + 1, r])):
                mem[i, 2 + col * nc + r] = value
    return mem


@jit.kernel
def rk4_delays(system, cols, harm, plan, start, outputs, G, samples, bound, sq):
    """Integrate ``system`` (``DelayedRhs``) by RK4 over the steps of ``plan`` from the history ``start``.

    ``cols``: the state components the delayed terms read.  Samples at ``samples.t`` go to ``samples.y`` and
    ``samples.z``, with ``z = G [y, D, u]`` (``output_map``: ``Cy y + Cd y'`` with ``y'`` from the right-hand
    side, ``D`` the delayed block at the sample time); ``sq[j]`` receives ``int z_j^2 dt``.  Returns
    ``(samples written, time reached, stopped)``; ``stopped`` when the state left ``|y_r| <= bound`` or
    stopped being finite (no sample from that step).

    Long because the step and the samples are written into the loop (see the comment above ``MEM_Y0``).
    The first stage reads the delayed values on the right of a breakpoint (for a retarded system they are
    those of the previous step's end), the later stages on the left.
    """
    A0, Ad, Nd, B, delays, neutral = system
    force, omega, phase = harm
    breaks, counts, ring, eps = plan
    Cy, Cd = outputs
    out_t, out_z, out_y = samples
    n, nd, nc, nz, H = A0.shape[0], delays.shape[0], cols.shape[0], Cy.shape[0], start.t.shape[0] - 1
    size = (3 if neutral else 1) * nd * nc
    o0, oe, ou, oz = n, n + 2 * size, n + 3 * size, 3 * n + 2 * nc
    mem = _memory(start.t, start.y, start.f, start.p, ring)
    ptr, sptr = np.zeros((2, nd), np.int64), np.zeros((2, nd), np.int64)
    for k in range(nd):  # the last history step, number and slot H - 1
        ptr[0, k], ptr[1, k], sptr[0, k], sptr[1, k] = H - 1, H - 1, H - 1, H - 1
    v, w, vs = np.zeros(ou + (5 if neutral else 3)), np.zeros(oz + 4 * nz), np.zeros(n + size + 1)
    MT, S, y = np.zeros((v.shape[0], w.shape[0])), np.zeros((8, n)), start.y0.copy()
    k_out, idx, slot, a = H - H, H, H % ring, 0.0
    # np.False_, np.True_ and np.int64(2) below: numba compiles a kernel anew for each literal argument
    u1, du1 = _cosines(force, omega, phase, 0.0, np.False_), _cosines(force, omega, phase, 0.0, np.True_)
    for j in range(nz):
        sq[j] = 0.0
    for i in range(breaks.shape[0]):
        b, m = breaks[i], counts[i]
        h = (b - a) / m
        matrix = m > v.shape[0]
        if matrix:
            _build(MT, h, A0, Ad, Nd, B, cols, Cy, Cd, neutral, S)
        for r in range(m):
            t0, t1 = a + r * h, (b if r == m - 1 else a + (r + 1) * h)
            hs = t1 - t0
            restart = neutral or idx == H  # else D(t0) is D(t1) of the step before
            if not restart:
                for q in range(size):
                    v[o0 + q] = v[oe + q]
            if nd:
                _past(ptr, t0, t1, 0 if restart else 1, eps, max(0, idx - ring), idx - 1, delays, mem, neutral, v,
                      o0)
            for q in range(n):
                v[q] = y[q]
            v[ou], v[ou + 1], v[ou + 2] = u1, 0.0, 0.0
            if neutral:
                v[ou + 3], v[ou + 4] = du1, 0.0
            for j in range(force.shape[0]):  # u(t0 + h/2), u(t1), u'(t1) (the sum of cosines written out here)
                v[ou + 1] += force[j] * math.cos(omega[j] * (t0 + 0.5 * hs) + phase[j])
                v[ou + 2] += force[j] * math.cos(omega[j] * t1 + phase[j])
                if neutral:
                    v[ou + 4] -= force[j] * omega[j] * math.sin(omega[j] * t1 + phase[j])
            u1, du1 = v[ou + 2], (v[ou + 4] if neutral else 0.0)
            if matrix:  # w = MT^T v, by columns
                for q in range(w.shape[0]):
                    w[q] = 0.0
                for j in range(v.shape[0]):
                    vj = v[j]
                    for q in range(w.shape[0]):
                        w[q] += MT[j, q] * vj
            else:
                _direct(v, w, hs, A0, Ad, Nd, B, cols, Cy, Cd, neutral, S)
            for j in range(nz):
                z1, z2, z3, z4 = w[oz + j], w[oz + nz + j], w[oz + 2 * nz + j], w[oz + 3 * nz + j]
                sq[j] += hs / 6.0 * (z1 * z1 + 2.0 * (z2 * z2 + z3 * z3) + z4 * z4)
            for q in range(n):
                if not abs(w[q]) <= bound:
                    return k_out, t1, True
            mem[slot, 0], mem[slot, 1] = t0, t1
            for q in range(nc):
                c = cols[q]
                mem[slot, 2 + MEM_Y0 * nc + q], mem[slot, 2 + MEM_F0 * nc + q] = y[c], w[n + c]
                mem[slot, 2 + MEM_Y1 * nc + q], mem[slot, 2 + MEM_F1 * nc + q] = w[c], w[2 * n + c]
                mem[slot, 2 + MEM_P0 * nc + q], mem[slot, 2 + MEM_P1 * nc + q] = w[3 * n + q], w[3 * n + nc + q]
            idx += 1
            slot = slot + 1 if slot + 1 < ring else 0
            final = i == breaks.shape[0] - 1 and r == m - 1
            while k_out < out_t.shape[0] and (out_t[k_out] <= t1 or final):  # samples in [t0, t1]: cubic Hermite
                t = out_t[k_out]
                th = min(max((t - t0) / hs, 0.0), 1.0)
                t2, t3 = th * th, th * th * th
                ca, cb = 2.0 * t3 - 3.0 * t2 + 1.0, (t3 - 2.0 * t2 + th) * hs
                cc, cd = 3.0 * t2 - 2.0 * t3, (t3 - t2) * hs
                for q in range(n):
                    vs[q] = ca * y[q] + cb * w[n + q] + cc * w[q] + cd * w[2 * n + q]
                    out_y[k_out, q] = vs[q]
                if nd:
                    _past(sptr, t, t, np.int64(2), eps, max(0, idx - ring), idx - 1, delays, mem, neutral, vs,
                          n - 2 * size)
                vs[n + size] = 0.0
                for j in range(force.shape[0]):
                    vs[n + size] += force[j] * math.cos(omega[j] * t + phase[j])
                for j in range(nz):
                    acc = 0.0
                    for q in range(vs.shape[0]):
                        acc += G[j, q] * vs[q]
                    out_z[k_out, j] = acc
                k_out += 1
            for q in range(n):
                y[q] = w[q]
        a = b
    return k_out, a, False


@dataclass(frozen=True)
class DelaySolution:
    """Result of ``integrate_delays``: samples, continuous mean squares, and where it ended.

    ``t`` (s) the sample times reached; ``z[k, j]`` output ``j`` at ``t[k]``; ``y[k]`` the state;
    ``mean_square[j] = (1/T) int_0^T z_j^2 dt``, ``T = t_reached``; ``stopped``: the state left the bound
    (at ``t_reached``); ``max_step`` (s) the longest step, ``steps`` how many were planned, ``breakpoints``
    how many times the steps land on; ``delays`` (s) the distinct positive delays the integrator saw.
    """

    t: np.ndarray
    z: np.ndarray
    y: np.ndarray
    mean_square: np.ndarray
    t_reached: float
    stopped: bool
    max_step: float
    steps: int
    breakpoints: int
    delays: np.ndarray
    neutral: bool

    @property
    def rms(self) -> np.ndarray:
        """Continuous RMS of each output over ``[0, t_reached]``."""
        return np.sqrt(self.mean_square)


def reduce_delays(A0: np.ndarray, A: np.ndarray, N: np.ndarray, B: np.ndarray, delays: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The same system with only distinct positive delays that act: zero delays folded into ``A0`` (a zero-delay
    ``N`` by solving ``(I - N) y' = ...``), equal delays merged, delays with ``A_k = N_k = 0`` dropped."""
    zero = delays == 0.0
    A0 = A0 + A[zero].sum(axis=0)
    E = np.eye(A0.shape[0]) - N[zero].sum(axis=0)
    keep = ~zero & (np.any(A != 0.0, axis=(1, 2)) | np.any(N != 0.0, axis=(1, 2)))
    taus = np.unique(delays[keep])
    A_m = np.array([A[keep & (delays == tau)].sum(axis=0) for tau in taus]).reshape(-1, *A0.shape)
    N_m = np.array([N[keep & (delays == tau)].sum(axis=0) for tau in taus]).reshape(-1, *A0.shape)
    if np.any(zero & np.any(N != 0.0, axis=(1, 2))):
        if np.linalg.cond(E) * np.finfo(float).eps > 1.0:
            raise InputError("the undelayed derivative terms make I - N singular: y' is not defined")
        A0, B = np.linalg.solve(E, A0), np.linalg.solve(E, B)
        A_m, N_m = np.linalg.solve(E, A_m), np.linalg.solve(E, N_m)
    return A0, A_m, N_m, B, taus


def default_step(A0: np.ndarray, A: np.ndarray, N: np.ndarray, omega: float, factor: float = STEP_FACTOR) -> float:
    """Largest step (s) for about 1e-8 relative accuracy: ``factor / lambda_ref``, as ``integrate.default_step``.

    ``lambda_ref`` (1/s): the largest of ``omega`` and the spectral radii of ``A0`` and of
    ``(I -+ S_N)^-1 (A0 +- S_A)``, ``S`` the sums of the delayed matrices (every delayed term in and out of phase).
    """
    n = A0.shape[0]
    SA, SN = A.sum(axis=0), N.sum(axis=0)
    radii = [abs(omega), float(np.max(np.abs(np.linalg.eigvals(A0)))) if n else 0.0]
    for sign in (1.0, -1.0):
        E = np.eye(n) - sign * SN
        if n and np.linalg.cond(E) < 1e12:
            radii.append(float(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(E, A0 + sign * SA))))))
    return factor / max(max(radii), 1e-12)


def breakpoints(delays: np.ndarray, t_end: float, neutral: bool, cap: int = MAX_BREAKPOINTS) -> np.ndarray:
    """Sorted times in ``(0, t_end)`` where the solution may lose smoothness, then ``t_end`` (s).

    Sums ``sum_k n_k tau_k`` with ``sum_k n_k <= ORDER`` (retarded) or any (neutral); ``SizeLimitError``
    as soon as more than ``cap`` would be needed (before any integration).
    """
    nd = delays.shape[0]
    if nd == 0:
        return np.array([float(t_end)])
    vectors, values = np.zeros((1, nd), dtype=np.int64), [np.zeros(0)]
    level, count = 0, 0
    while vectors.shape[0] and (neutral or level < ORDER):
        vectors = np.unique((vectors[:, None, :] + np.eye(nd, dtype=np.int64)[None]).reshape(-1, nd), axis=0)
        sums = vectors @ delays
        vectors, sums = vectors[sums < t_end], sums[sums < t_end]
        count += sums.shape[0]
        if count > cap:
            kind = "every sum of delays (a neutral system)" if neutral else f"sums of up to {ORDER} delays"
            raise SizeLimitError(f"delays {', '.join(f'{d:g}' for d in delays)} s over {t_end:g} s: more than {cap} "
                                 f"breakpoints ({kind}) to step onto; use a shorter t_end")
        values.append(sums)
        level += 1
    times = np.sort(np.concatenate(values + [np.array([t_end])]))
    merge = MERGE_RELATIVE * (t_end + (float(delays.max()) if nd else 0.0))
    keep = np.concatenate((np.diff(times) > merge, [True]))
    times = times[keep]
    times[-1] = t_end
    return times[times > merge]


def step_counts(breaks: np.ndarray, max_step: float) -> np.ndarray:
    """Equal steps of at most ``max_step`` in each segment between successive breakpoints (from 0)."""
    lengths = np.diff(np.concatenate(([0.0], breaks)))
    return np.maximum(1, np.ceil(lengths / max_step - 1e-12)).astype(np.int64)


def ring_size(breaks: np.ndarray, counts: np.ndarray, max_step: float, tau_max: float, history_steps: int) -> int:
    """Memory slots that hold every step within ``tau_max`` of the current one, and the history.

    A segment of ``m >= 2`` steps has steps longer than ``max_step / 2``, so a window of length ``W`` meets at
    most ``2 W / max_step + 2 (segments it meets)`` steps.
    """
    window = tau_max + max_step
    inside = np.searchsorted(breaks, breaks + window, side="right") - np.arange(breaks.shape[0])
    bound = 2 * math.ceil(window / max_step) + 2 * (int(inside.max()) + 1) + 4
    return int(min(bound, int(counts.sum()) + 1) + history_steps + 1)


History = np.ndarray | Callable[[float], np.ndarray] | None


def history_grid(history: History, history_derivative: Callable[[float], np.ndarray] | None, n: int,
                 tau_max: float, max_step: float, neutral: bool) -> tuple[np.ndarray, ...]:
    """``(y0, t, y, f, p)`` of ``PastStart`` on full states: one pseudo-step for a constant history, else steps of
    at most ``max_step`` over ``[-tau_max, 0]`` with the values and slopes of the history function."""
    if history is None or not callable(history):
        value = np.zeros(n) if history is None else np.asarray(history, dtype=np.float64).reshape(-1)
        if value.shape != (n,) or not np.all(np.isfinite(value)):
            raise InputError(f"the constant history must have {n} finite entries")
        t = np.array([-max(tau_max, 1.0), 0.0])
        return value.copy(), t, np.tile(value, (2, 1)), np.zeros((2, n)), np.zeros((2, n))
    if neutral:
        raise InputError("a neutral system takes a constant history here (its delayed y' needs y'' of the history)")
    if history_derivative is None:
        raise InputError("a history function needs history_derivative (its time derivative) for the dense output")
    count = max(1, math.ceil(tau_max / max_step))
    t = np.linspace(-tau_max, 0.0, count + 1)

    def sample(fun: Callable[[float], np.ndarray]) -> np.ndarray:
        rows = np.array([np.asarray(fun(float(s)), dtype=np.float64).reshape(-1) for s in t])
        if rows.shape != (count + 1, n) or not np.all(np.isfinite(rows)):
            raise InputError(f"the history function and its derivative must return {n} finite entries")
        return rows

    y = sample(history)
    return y[-1].copy(), t, y, sample(history_derivative), np.zeros((count + 1, n))


def output_map(system: DelayedRhs, cols: np.ndarray, Cy: np.ndarray, Cd: np.ndarray) -> np.ndarray:
    """``G`` with ``z = Cy y + Cd y' = G [y, D, u]``: ``y'`` from the right-hand side, ``D`` the delayed block
    (values, and for a neutral system first and second derivatives, of the components ``cols``)."""
    A0, Ad, Nd, B, delays, neutral = system
    nd, nc = delays.shape[0], cols.shape[0]
    kinds = [Ad, Nd, np.zeros_like(Nd)] if neutral else [Ad]
    blocks = [np.hstack([Cd @ M[k] for k in range(nd)]) if nd else np.zeros((Cy.shape[0], 0)) for M in kinds]
    G = np.hstack([Cy + Cd @ A0, *blocks, (Cd @ B)[:, None]])
    return np.ascontiguousarray(G.reshape(Cy.shape[0], A0.shape[0] + len(kinds) * nd * nc + 1))


def _plan(delays: np.ndarray, t_end: float, neutral: bool, max_step: float) -> tuple[np.ndarray, np.ndarray]:
    """Breakpoints and step counts per segment; memory of the enumeration checked first."""
    nd = delays.shape[0]
    level_size = MAX_BREAKPOINTS if neutral else min(MAX_BREAKPOINTS, math.comb(ORDER + nd, nd))
    limits.check_memory(f"{nd} delays: the breakpoints", float(level_size) * nd * nd * 8)
    breaks = breakpoints(delays, t_end, neutral)
    return breaks, step_counts(breaks, max_step)


def _check_arguments(A0: np.ndarray, A: np.ndarray, N: np.ndarray, B: np.ndarray, delays: np.ndarray,
                     Cy: np.ndarray, Cd: np.ndarray, t_end: float) -> None:
    n = A0.shape[0]
    nd = delays.shape[0]
    if A0.shape != (n, n) or A.shape != (nd, n, n) or N.shape != (nd, n, n) or B.shape != (n,):
        raise InputError("inconsistent shapes: A0 (n, n), A and N (delays, n, n), B (n,)")
    if Cy.ndim != 2 or Cy.shape[1] != n or Cd.shape != Cy.shape:
        raise InputError("inconsistent shapes: Cy and Cd must be (outputs, n)")
    if not all(np.all(np.isfinite(M)) for M in (A0, A, N, B, Cy, Cd)):
        raise InputError("the system's matrices must be finite")
    if not (np.all(np.isfinite(delays)) and np.all(delays >= 0.0)):
        raise InputError(f"delays must be finite and >= 0, got {delays.tolist()}")
    if not (t_end > 0.0 and math.isfinite(t_end)):
        raise InputError(f"t_end must be finite and > 0, got {t_end!r}")


def _sample_times(out_t: np.ndarray | None, t_end: float) -> np.ndarray:
    out_t = np.zeros(0) if out_t is None else np.ascontiguousarray(out_t, dtype=np.float64).reshape(-1)
    if out_t.size and (np.any(np.diff(out_t) < 0) or out_t[0] < 0 or out_t[-1] > t_end * (1 + 1e-12)):
        raise InputError("sample times must be sorted and inside [0, t_end]")
    return out_t


def integrate_delays(A0: np.ndarray, A: np.ndarray, B: np.ndarray, delays: np.ndarray, t_end: float,
                     excitation: Excitation, Cy: np.ndarray, Cd: np.ndarray, out_t: np.ndarray | None = None,
                     N: np.ndarray | None = None, max_step: float | None = None, history: History = None,
                     history_derivative: Callable[[float], np.ndarray] | None = None,
                     bound: float = math.inf) -> DelaySolution:
    """Solve ``y' = A0 y + sum_k (A[k] y + N[k] y')(t - delays[k]) + B u(t)`` on ``[0, t_end]`` (s).

    ``A``, ``N``: (nd, n, n), ``N = None`` for a retarded system; ``u`` the ``excitation``; outputs
    ``z = Cy y + Cd y'`` sampled at ``out_t`` (default: none).  ``history``: ``None`` (zero), a constant state,
    or a function ``phi(t)`` of ``t <= 0`` with ``history_derivative`` (retarded systems only).  ``max_step``
    defaults to ``default_step`` and is cut to the shortest delay.  The run stops early when a state
    component exceeds ``bound`` in size or stops being finite.
    """
    A0, A, B = (np.ascontiguousarray(M, dtype=np.float64) for M in (A0, A, B))
    delays = np.ascontiguousarray(delays, dtype=np.float64).reshape(-1)
    A = A.reshape(delays.shape[0], *A0.shape) if A.size == 0 else A
    N = np.zeros_like(A) if N is None else np.ascontiguousarray(N, dtype=np.float64)
    Cy, Cd = (np.ascontiguousarray(np.atleast_2d(M), dtype=np.float64) for M in (Cy, Cd))
    _check_arguments(A0, A, N, B, delays, Cy, Cd, t_end)
    A0, A, N, B, delays = reduce_delays(A0, A, N, B, delays)
    neutral = bool(np.any(N != 0.0))
    if max_step is None:
        max_step = default_step(A0, A, N, excitation.max_omega)
    if not (max_step > 0.0 and math.isfinite(max_step)):
        raise InputError(f"max_step must be finite and > 0, got {max_step!r}")
    h_max = min(float(max_step), float(delays.min())) if delays.size else float(max_step)
    out_t = _sample_times(out_t, t_end)
    breaks, counts = _plan(delays, float(t_end), neutral, h_max)
    tau_max = float(delays.max()) if delays.size else 0.0
    hist_steps = max(1, math.ceil(tau_max / h_max)) if callable(history) else 1
    limits.simulation(out_t.size, int(counts.sum()) + hist_steps, name=f"t_end {t_end:g} s at steps <= {h_max:.3g} s")
    ring = ring_size(breaks, counts, h_max, tau_max, hist_steps)
    cols = np.flatnonzero(np.any(A != 0.0, axis=(0, 1)) | np.any(N != 0.0, axis=(0, 1))).astype(np.int64)
    limits.check_memory(f"t_end {t_end:g} s: memory of the delayed steps", float(ring) * (6 * cols.size + 2) * 8)
    y0, ht, hy, hf, hp = history_grid(history, history_derivative, A0.shape[0], tau_max, h_max, neutral)
    rhs = DelayedRhs(A0, np.ascontiguousarray(A[:, :, cols]), np.ascontiguousarray(N[:, :, cols]), B, delays, neutral)
    start = PastStart(y0, ht, *(np.ascontiguousarray(a[:, cols]) for a in (hy, hf, hp)))
    samples = Samples(out_t, np.zeros((out_t.size, Cy.shape[0])), np.zeros((out_t.size, A0.shape[0])))
    sq = np.zeros(Cy.shape[0])
    bound = float(bound) if math.isfinite(bound) else np.finfo(np.float64).max
    plan = StepPlan(breaks, counts, ring, 0.5 * MERGE_RELATIVE * (t_end + tau_max))
    harm = Harmonics(excitation.force, excitation.omega, excitation.phase)
    G = output_map(rhs, cols, Cy, Cd)
    count, t_reached, stopped = rk4_delays(rhs, cols, harm, plan, start, OutputRows(Cy, Cd), G, samples, bound, sq)
    mean_square = sq / t_reached if t_reached > 0 else np.full_like(sq, np.nan)
    return DelaySolution(out_t[:count].copy(), samples.z[:count], samples.y[:count], mean_square, float(t_reached),
                         bool(stopped), h_max, int(counts.sum()), int(breaks.size - 1), delays, neutral)
