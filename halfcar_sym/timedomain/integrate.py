"""Fixed-step RK4 for the linear constant-delay system y' = A0 y + A1 y(t - tau) + B sum_j F_j cos(omega_j t).

Method.  The step is an integer fraction of the delay, ``h = tau / m``, so the
delayed argument of every Runge-Kutta stage, ``t_n + c_i h - tau``, is the same
stage of step ``n - m``.  The delayed term of stage ``i`` is therefore the
stored *stage value* ``Y_{n-m,i}`` itself: no interpolation at all.  This is
exactly classical RK4 applied to the method-of-steps ODE (the chain
``z_k(s) = y(s + k tau)`` on ``[0, tau]``), so the method keeps its full order 4
in spite of the derivative jumps at ``t = 0, tau, 2 tau, ...``, which all fall on
grid points.  With ``tau = 0`` the delayed term is the current state (the ODE
``y' = (A0 + A1) y + B u``).

Outputs ``z = Cy y + Cd y'`` (a displacement is a row of ``Cy``, an acceleration a
row of ``Cd`` acting on the right-hand side, never a difference quotient).  The
integrals ``int z_k^2 dt`` are carried as extra quadrature states by the same RK
stages, so the continuous RMS has the integrator's order and does not depend on
the output rate.  Output samples off the grid use the cubic Hermite interpolant
of ``(y_n, y'_n, y_{n+1}, y'_{n+1})`` (error O(h^4), like the method), with
``y'`` at the sample taken from the right-hand side at the interpolated current
and delayed states.  A final step shorter than ``h`` (when ``t_end`` is not a
multiple of ``h``) takes its delayed stages from that interpolant.

The kernels take arrays and named tuples of arrays (``LinearDde``, ``StepGrid``, ...),
never jitted functions as arguments, so numba's cache serves every later process.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from halfcar_sym.core import jit
from halfcar_sym.core.errors import InputError

#: Classical RK4 nodes (stages 2 and 3 share c = 1/2 but have different stage values).
RK4_C = (0.0, 0.5, 0.5, 1.0)
#: Order of the method (global error O(h^4)).
ORDER = 4
#: Default accuracy knob: the step is at most ``STEP_FACTOR / lambda_ref`` (see ``default_step``).
STEP_FACTOR = 0.02


class LinearDde(NamedTuple):
    """The right-hand side ``y' = A0 y + A1c y[dcols](t - tau) + B u(t)``.

    ``A1c``: the columns ``dcols`` of A1, the state components the delayed term reads
    (none for ``m = 0``, where the caller folds A1 into A0).
    """

    A0: np.ndarray
    A1c: np.ndarray
    B: np.ndarray
    dcols: np.ndarray


class Drive(NamedTuple):
    """The excitation ``u(t) = sum_j forces[j] cos(omegas[j] t)`` (input unit, rad/s); one line or several."""

    forces: np.ndarray
    omegas: np.ndarray


class StepGrid(NamedTuple):
    """``n_steps`` steps of ``h`` (s), ``h = tau / m``, then one of ``h_last`` (0: none), and their maps.

    ``MT``: the transpose of ``step_matrix`` for ``h``; ``MT_last`` that of the final step.
    """

    h: float
    m: int
    n_steps: int
    h_last: float
    MT: np.ndarray
    MT_last: np.ndarray


class HistoryGrid(NamedTuple):
    """The state at t = 0 and the history of the delayed components on the grid ``t_j = j h``, ``j = -m .. 0``.

    ``stage[j + m, i]`` = phi(t_j + c_i h) (j < 0), ``y[j + m]`` = phi(t_j), ``f[j + m]`` =
    phi'(t_j) (left derivative at 0).
    """

    y0: np.ndarray
    stage: np.ndarray
    y: np.ndarray
    f: np.ndarray


class OutputMap(NamedTuple):
    """Outputs ``z = Gy y + Gd y_delayed + gb u``: ``Cy y + Cd y'`` with ``y'`` from the right-hand side."""

    Gy: np.ndarray
    Gd: np.ndarray
    gb: np.ndarray


class Samples(NamedTuple):
    """Sample times (sorted, s) and where the samples go: ``z[k]`` the outputs, ``y[k]`` the state."""

    t: np.ndarray
    z: np.ndarray
    y: np.ndarray


@jit.inner
def _hermite_coeffs(h, theta):
    """Weights of (y0, f0, y1, f1) in the cubic Hermite interpolant on a step of length h at fraction theta."""
    t2 = theta * theta
    t3 = t2 * theta
    return 2.0 * t3 - 3.0 * t2 + 1.0, (t3 - 2.0 * t2 + theta) * h, 3.0 * t2 - 2.0 * t3, (t3 - t2) * h


@jit.inner
def _past_dense(j, theta, h, m, grid_y, grid_f, hist_y, hist_f, out):
    """Delayed components at t_j + theta h of a past step j (j < 0: the history grid), by cubic Hermite."""
    a, b, c, d = _hermite_coeffs(h, theta)
    if j < 0:
        for r in range(out.shape[0]):
            out[r] = a * hist_y[j + m, r] + b * hist_f[j + m, r] + c * hist_y[j + m + 1, r] + d * hist_f[j + m + 1, r]
    else:
        size = grid_y.shape[0]
        i0 = j % size
        i1 = (j + 1) % size
        for r in range(out.shape[0]):
            out[r] = a * grid_y[i0, r] + b * grid_f[i0, r] + c * grid_y[i1, r] + d * grid_f[i1, r]


@jit.inner
def _apply(MT, v, w):
    """w = M v for M stored transposed (MT = M^T), as column updates (2-D indexing: no row views)."""
    for r in range(w.shape[0]):
        w[r] = 0.0
    for j in range(v.shape[0]):
        vj = v[j]
        for r in range(w.shape[0]):
            w[r] += MT[j, r] * vj


# The helpers below run once per step or per sample, so they take arrays, not records (a record handed to a
# helper costs a reference-count update per array on every call).  ``inline="always"`` marks the ones that
# are faster written into the loop; the others (``_apply`` above all) are faster as plain calls, which pass
# their arrays without reference counting.  Measured on the half-car's 5 s run, bench/bench_simulation.py.
#
# Offsets in v = [y, D1, D2, D3, D4, D1', u0, u_mid, u_end] and w = [y1, f1[dcols], Y2c, Y3c, Y4c, z1..z4]
# (n states, nd delayed components): D_i at n + (i - 1) nd, D1' at n + 4 nd, u at n + 5 nd; f1 at n,
# Y2c at n + nd, z1 at n + 4 nd.


class DelayMemory(NamedTuple):
    """The delayed components at t = 0: their stage values of steps ``-m .. -1`` (``ring[j % m, i]``), and
    their values and slopes on the dense-output grid (``m + 2`` rows, row 0 = t = 0; the rest filled as the
    integration goes)."""

    ring: np.ndarray
    grid_y: np.ndarray
    grid_f: np.ndarray


def delay_memory(system: LinearDde, drive: Drive, m: int, history: HistoryGrid) -> DelayMemory:
    """The ``DelayMemory`` at t = 0; the slope there is y'(0+), with the delayed state phi(-tau).

    Plain Python, once per run (the sums in the kernel's order, so the numbers are the same as if it
    were compiled into the kernel).
    """
    A0, A1c, B, dcols = system
    y0, stage = history.y0, history.stage
    n, nd = y0.shape[0], dcols.shape[0]
    u0 = 0.0
    for f, w in zip(drive.forces.tolist(), drive.omegas.tolist()):
        u0 += f * math.cos(w * 0.0)
    ring = np.zeros((max(m, 1), 4, nd))
    ring[:m] = stage[:m]
    grid_y = np.zeros((m + 2, nd))
    grid_f = np.zeros((m + 2, nd))
    for r in range(nd):
        c = int(dcols[r])
        acc = float(B[c]) * u0
        for q in range(n):
            acc += float(A0[c, q]) * float(y0[q])
        for q in range(nd):
            acc += float(A1c[c, q]) * float(stage[0, 0, q])
        grid_y[0, r] = y0[c]
        grid_f[0, r] = acc
    return DelayMemory(ring, grid_y, grid_f)


@jit.inlined
def _drive_at(forces, omegas, t):
    """``u(t) = sum_j forces[j] cos(omegas[j] t)``, added in order from 0.0 (one line: exactly ``F cos(w t)``)."""
    acc = 0.0
    for j in range(forces.shape[0]):
        acc += forces[j] * math.cos(omegas[j] * t)
    return acc


@jit.inlined
def _from_ring(step, m, n, dcols, ring, v):
    """Delayed stages of step ``step - m`` from the ring into ``v``; this step's first stage into the ring."""
    nd = dcols.shape[0]
    slot = step % m
    for r in range(nd):
        for i in range(4):
            v[n + i * nd + r] = ring[slot, i, r]
        ring[slot, 0, r] = v[dcols[r]]
    nxt = (step + 1) % m  # holds step + 1 - m (for m = 1: this step, just stored)
    for r in range(nd):
        v[n + 4 * nd + r] = ring[nxt, 0, r]


@jit.inlined
def _into_ring(slot, n, w, ring):
    """This step's stages 2-4 of the delayed components (``w``) into the ring."""
    nd = ring.shape[2]
    for r in range(nd):
        ring[slot, 1, r] = w[n + nd + r]
        ring[slot, 2, r] = w[n + 2 * nd + r]
        ring[slot, 3, r] = w[n + 3 * nd + r]


@jit.inner
def _short_step(j, hs, h, m, grid_y, grid_f, hist_y, hist_f, MT_last, v, w, di):
    """The final step, of length ``hs < h`` (``m > 0``): delayed stages from the dense output of past step ``j``."""
    nd = di.shape[0]
    n = v.shape[0] - 5 * nd - 3
    for i, theta in enumerate((0.0, 0.5 * hs / h, 0.5 * hs / h, hs / h)):
        _past_dense(j, theta, h, m, grid_y, grid_f, hist_y, hist_f, di)
        for r in range(nd):
            v[n + i * nd + r] = di[r]
    for r in range(nd):
        v[n + 4 * nd + r] = v[n + 3 * nd + r]
    _apply(MT_last, v, w)


@jit.inlined
def _add_squares(w, o_z, hs, sq):
    """``sq[k] += int z_k^2 dt`` over the step, by the RK4 weights on the stage outputs (at ``w[o_z:]``)."""
    nz = sq.shape[0]
    for k in range(nz):
        z1 = w[o_z + k]
        z2 = w[o_z + nz + k]
        z3 = w[o_z + 2 * nz + k]
        z4 = w[o_z + 3 * nz + k]
        sq[k] += hs / 6.0 * (z1 * z1 + 2.0 * (z2 * z2 + z3 * z3) + z4 * z4)


@jit.kernel
def _inside(w, n, bound):
    """Whether the new state ``w[:n]`` is finite and inside ``|y_r| <= bound``."""
    for r in range(n):
        if not (abs(w[r]) <= bound):
            return False
    return True


@jit.inner
def _store_dense(step, n, dcols, w, grid_y, grid_f):
    """Keep the delayed components and their slopes at the step's end (``w[dcols]``, ``w[n:]``) for the dense output."""
    g = (step + 1) % grid_y.shape[0]
    for r in range(dcols.shape[0]):
        grid_y[g, r] = w[dcols[r]]
        grid_f[g, r] = w[n + r]


@jit.inlined
def _end_slopes(A0, A1c, B, u0, u1, v, w, fa, fb):
    """``fa``, ``fb``: the slopes at the step's start and end, from the right-hand side."""
    n, nd = A0.shape[0], A1c.shape[1]
    for r in range(n):
        a = B[r] * u0
        b = B[r] * u1
        for q in range(n):
            a += A0[r, q] * v[q]
            b += A0[r, q] * w[q]
        for q in range(nd):
            a += A1c[r, q] * v[n + q]
            b += A1c[r, q] * v[n + 4 * nd + q]
        fa[r] = a
        fb[r] = b


@jit.inlined
def _hermite_state(hs, theta, v, fa, w, fb, yi):
    """``yi``: the state at fraction ``theta`` of a step of length ``hs``, by cubic Hermite."""
    a, b, c, d = _hermite_coeffs(hs, theta)
    for r in range(yi.shape[0]):
        yi[r] = a * v[r] + b * fa[r] + c * w[r] + d * fb[r]


@jit.inlined
def _write_sample(k, u, yi, di, Gy, Gd, gb, out_z, out_y):
    """Sample ``k``: outputs ``Gy yi + Gd di + gb u`` and the state ``yi``."""
    for j in range(gb.shape[0]):
        acc = gb[j] * u
        for q in range(yi.shape[0]):
            acc += Gy[j, q] * yi[q]
        for q in range(di.shape[0]):
            acc += Gd[j, q] * di[q]
        out_z[k, j] = acc
    for r in range(yi.shape[0]):
        out_y[k, r] = yi[r]


@jit.kernel
def rk4_dde(system, drive, grid, history, memory, outputs, samples, bound, sq):
    """Integrate y' = A0 y + A1 y(t - m h) + B u(t) (``u`` the ``Drive``'s cosines) by RK4, step h (module doc).

    The records are described at their classes; each step is the map ``w = M v`` of ``step_matrix``.
    Samples at ``samples.t`` go to ``samples.y`` and ``samples.z``; ``sq[k]`` receives ``int z_k^2 dt``.
    Returns ``(samples written, time reached, stopped)``; ``stopped`` when the state left ``|y_r| <= bound``
    or stopped being finite, at the time reached (no sample is written from that step).
    """
    A0, A1c, B, dcols = system
    forces, omegas = drive
    h, m, n_steps, h_last, MT, MT_last = grid
    Gy, Gd, gb = outputs
    out_t, out_z, out_y = samples
    y0, _, hist_y, hist_f = history
    n, nd, n_out = A0.shape[0], dcols.shape[0], out_t.shape[0]
    u0 = _drive_at(forces, omegas, 0.0)
    ring, grid_y, grid_f = memory
    v, w = np.zeros(MT.shape[0]), np.zeros(MT.shape[1])
    fa, fb, yi, di = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(nd)
    for q in range(n):  # element by element: a slice assignment compiles numba's shape-error message
        v[q] = y0[q]
    sq[:] = 0.0
    k_out = 0
    total = n_steps + (1 if h_last > 0.0 else 0)
    for step in range(total):
        last = step == n_steps
        hs = h_last if last else h
        t0 = step * h
        t1 = t0 + hs if last else (step + 1) * h
        u1 = _drive_at(forces, omegas, t1)
        v[n + 5 * nd], v[n + 5 * nd + 1], v[n + 5 * nd + 2] = u0, _drive_at(forces, omegas, t0 + 0.5 * hs), u1
        if m > 0 and not last:
            _from_ring(step, m, n, dcols, ring, v)
            _apply(MT, v, w)
            _into_ring(step % m, n, w, ring)
        elif m > 0:
            _short_step(step - m, hs, h, m, grid_y, grid_f, hist_y, hist_f, MT_last, v, w, di)
        elif last:
            _apply(MT_last, v, w)
        else:
            _apply(MT, v, w)
        _add_squares(w, n + 4 * nd, hs, sq)
        if not _inside(w, n, bound):
            return k_out, t1, True
        if not last:
            _store_dense(step, n, dcols, w, grid_y, grid_f)
        # Samples in [t0, t1] (all remaining ones on the final step), from f_n and f_{n+1} by the right-hand side.
        final = step == total - 1
        if k_out < n_out and (out_t[k_out] <= t1 or final):
            _end_slopes(A0, A1c, B, u0, u1, v, w, fa, fb)
        while k_out < n_out and (out_t[k_out] <= t1 or final):
            t = out_t[k_out]
            theta = min(max((t - t0) / hs, 0.0), 1.0)
            _hermite_state(hs, theta, v, fa, w, fb, yi)
            if m > 0:
                _past_dense(step - m, theta * hs / h, h, m, grid_y, grid_f, hist_y, hist_f, di)
            _write_sample(k_out, _drive_at(forces, omegas, t), yi, di, Gy, Gd, gb, out_z, out_y)
            k_out += 1
        for r in range(n):
            v[r] = w[r]
        u0 = u1
    return k_out, n_steps * h + h_last, False


def step_matrix(A0: np.ndarray, A1c: np.ndarray, B: np.ndarray, Cy: np.ndarray, Cd: np.ndarray, dcols: np.ndarray,
                h: float) -> np.ndarray:
    """The RK4 step of length h as a matrix ``M``: ``w = M v``.

    ``v = [y_n, D1, D2, D3, D4, D1', u_0, u_mid, u_end]``: the state at ``t_n``, the delayed
    components ``dcols`` used by stages 1-4, those used by ``f_{n+1}``, and the excitation
    at ``t_n``, ``t_n + h/2``, ``t_n + h``.  ``w = [y_{n+1}, f_{n+1}[dcols], Y2[dcols],
    Y3[dcols], Y4[dcols], z_1, z_2, z_3, z_4]``: the new state, its slope on the delayed
    components, the stage values kept for the delayed term, and the outputs
    ``z_i = Cy Y_i + Cd K_i`` at the four stages.  Built by running the stage formulas on the
    identity (the step is linear in ``v``).
    """
    n, nd = A0.shape[0], dcols.shape[0]
    q = n + 5 * nd + 3
    eye = np.eye(q)
    Ey = eye[:n]
    ED = [eye[n + k * nd:n + (k + 1) * nd] for k in range(5)]
    U0, Um, Ue = (np.outer(B, eye[q - 3 + k]) for k in range(3))
    K1 = A0 @ Ey + A1c @ ED[0] + U0
    Y2 = Ey + 0.5 * h * K1
    K2 = A0 @ Y2 + A1c @ ED[1] + Um
    Y3 = Ey + 0.5 * h * K2
    K3 = A0 @ Y3 + A1c @ ED[2] + Um
    Y4 = Ey + h * K3
    K4 = A0 @ Y4 + A1c @ ED[3] + Ue
    y1 = Ey + h / 6.0 * (K1 + 2.0 * K2 + 2.0 * K3 + K4)
    f1 = A0 @ y1 + A1c @ ED[4] + Ue
    z = [Cy @ Y + Cd @ K for Y, K in ((Ey, K1), (Y2, K2), (Y3, K3), (Y4, K4))]
    return np.vstack([y1, f1[dcols], Y2[dcols], Y3[dcols], Y4[dcols], *z])


@dataclass(frozen=True)
class DdeSolution:
    """Result of ``integrate``: samples, continuous mean squares, and where it ended.

    ``t`` (s) the sample times actually reached; ``z[k, j]`` output ``j`` at ``t[k]``;
    ``y[k]`` the state; ``mean_square[j] = (1/T) int_0^T z_j^2 dt`` over ``[0, T]``, ``T`` =
    ``t_reached``; ``stopped`` is true if the state left the bound (then ``t_reached`` is
    when); ``step`` = h and ``steps_per_delay`` = m (0 for ``tau = 0`` or when ``A1 = 0``).
    """

    t: np.ndarray
    z: np.ndarray
    y: np.ndarray
    mean_square: np.ndarray
    t_reached: float
    stopped: bool
    step: float
    steps_per_delay: int

    @property
    def rms(self) -> np.ndarray:
        """Continuous RMS of each output over ``[0, t_reached]``."""
        return np.sqrt(self.mean_square)


History = np.ndarray | Callable[[float], np.ndarray] | None


def drive_lines(force: float | np.ndarray, omega: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(forces, omegas)`` as two float64 arrays of one length >= 1, finite; else ``InputError``."""
    forces = np.ascontiguousarray(np.atleast_1d(np.asarray(force, dtype=np.float64)).reshape(-1))
    omegas = np.ascontiguousarray(np.atleast_1d(np.asarray(omega, dtype=np.float64)).reshape(-1))
    if forces.size == 0 or forces.shape != omegas.shape:
        raise InputError(f"force and omega: need one value each per line, got {forces.size} and {omegas.size}")
    if not (np.all(np.isfinite(forces)) and np.all(np.isfinite(omegas))):
        raise InputError("force and omega: every amplitude and frequency must be finite")
    return forces, omegas


def default_step(A0: np.ndarray, A1: np.ndarray, omega: float | np.ndarray, factor: float = STEP_FACTOR) -> float:
    """Largest step (s) for about 1e-8 relative accuracy: ``factor / lambda_ref``.

    ``lambda_ref`` (1/s) is the largest of the excitation frequencies (``omega``: one or several)
    and the spectral radii of ``A0``, ``A0 + A1`` and ``A0 - A1`` (the system's fastest rates with
    the delayed term in and out of phase).  RK4's relative error scales as ``(h lambda)^4``.
    """
    radii = [float(np.max(np.abs(np.atleast_1d(omega))))]
    radii += [float(np.max(np.abs(np.linalg.eigvals(M)))) for M in (A0, A0 + A1, A0 - A1)]
    return factor / max(max(radii), 1e-12)


def step_grid(tau: float, t_end: float, max_step: float) -> tuple[float, int, int, float]:
    """``(h, m, n_steps, h_last)``: ``h = tau / m <= max_step`` (``tau > 0``), full steps and a remainder.

    With ``tau = 0``: ``m = 0`` and ``h = t_end / n_steps``.  A remainder below ``1e-9 h`` is dropped.
    """
    if tau > 0.0:
        m = max(1, math.ceil(tau / max_step - 1e-12))
        h = tau / m
        ratio = t_end / h
        n_steps = round(ratio)
        if abs(ratio - n_steps) <= 1e-9 * max(1.0, ratio):
            return h, m, int(n_steps), 0.0
        n_steps = math.floor(ratio)
        return h, m, int(n_steps), t_end - n_steps * h
    n_steps = max(1, math.ceil(t_end / max_step - 1e-12))
    return t_end / n_steps, 0, n_steps, 0.0


def _history_arrays(history: History, history_derivative: Callable[[float], np.ndarray] | None, n: int, h: float,
                    m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The initial history on the step grid of ``[-tau, 0]``: (y0, stage values, grid values, slopes), full states."""
    rows = max(m, 1)
    if history is None or not callable(history):
        value = np.zeros(n) if history is None else np.asarray(history, dtype=np.float64).reshape(-1)
        if value.shape != (n,):
            raise InputError(f"the constant history must have {n} entries, got {value.shape[0]}")
        stage = np.broadcast_to(value, (rows, 4, n)).copy()
        grid = np.broadcast_to(value, (m + 1, n)).copy()
        return value.copy(), stage, grid, np.zeros((m + 1, n))
    if history_derivative is None:
        raise InputError("a history function needs history_derivative (its time derivative) for the dense output")

    def phi(fun: Callable[[float], np.ndarray], t: float) -> np.ndarray:
        value = np.asarray(fun(t), dtype=np.float64).reshape(-1)
        if value.shape != (n,):
            raise InputError(f"the history function must return {n} entries, got {value.shape[0]}")
        return value

    stage = np.zeros((rows, 4, n))
    grid = np.zeros((m + 1, n))
    slope = np.zeros((m + 1, n))
    for j in range(-m, 0):
        for i, c in enumerate(RK4_C):
            stage[j + m, i] = phi(history, (j + c) * h)
    for j in range(-m, 1):
        grid[j + m] = phi(history, j * h)
        slope[j + m] = phi(history_derivative, j * h)
    return phi(history, 0.0), stage, grid, slope


def integrate(A0: np.ndarray, A1: np.ndarray, B: np.ndarray, tau: float, t_end: float,
              force: float | np.ndarray, omega: float | np.ndarray, Cy: np.ndarray, Cd: np.ndarray,
              out_t: np.ndarray | None = None, max_step: float | None = None,
              history: History = None, history_derivative: Callable[[float], np.ndarray] | None = None,
              bound: float = math.inf) -> DdeSolution:
    """Solve ``y' = A0 y + A1 y(t - tau) + B sum_j force[j] cos(omega[j] t)`` on ``[0, t_end]`` (s, rad/s).

    ``force`` and ``omega``: one line (floats) or several (equal-length arrays); the sum of
    cosines is integrated as one input (not superposed run by run), so the RMS is that of the sum.

    ``Cy``, ``Cd`` (n_out x N) define outputs ``z = Cy y + Cd y'``; ``out_t`` the sample
    times (default: none).  ``history``: ``None`` (zero), a constant state, or a function
    ``phi(t)`` of ``t <= 0`` with ``history_derivative`` ``phi'(t)``; the initial state is
    ``phi(0)``.  ``max_step`` defaults to ``default_step``.  The run stops early when a
    state component exceeds ``bound`` in size or stops being finite.
    """
    A0 = np.ascontiguousarray(A0, dtype=np.float64)
    A1 = np.ascontiguousarray(A1, dtype=np.float64)
    B = np.ascontiguousarray(B, dtype=np.float64).reshape(-1)
    Cy = np.ascontiguousarray(np.atleast_2d(Cy), dtype=np.float64)
    Cd = np.ascontiguousarray(np.atleast_2d(Cd), dtype=np.float64)
    n = A0.shape[0]
    if A0.shape != (n, n) or A1.shape != (n, n) or B.shape != (n,) or Cy.shape[1] != n or Cd.shape != Cy.shape:
        raise ValueError("inconsistent shapes of A0, A1, B, Cy, Cd")
    if not (tau >= 0.0 and math.isfinite(tau)):
        raise InputError(f"the delay must be finite and >= 0, got {tau!r}")
    if not (t_end > 0.0 and math.isfinite(t_end)):
        raise InputError(f"t_end must be finite and > 0, got {t_end!r}")
    forces, omegas = drive_lines(force, omega)
    if max_step is None:
        max_step = default_step(A0, A1, omegas)
    if not max_step > 0.0:
        raise InputError(f"max_step must be > 0, got {max_step!r}")
    out_t = np.zeros(0) if out_t is None else np.ascontiguousarray(out_t, dtype=np.float64).reshape(-1)
    if out_t.size and (np.any(np.diff(out_t) < 0) or out_t[0] < 0 or out_t[-1] > t_end * (1 + 1e-12)):
        raise InputError("sample times must be sorted and inside [0, t_end]")
    if not np.any(A1):  # no delayed term (e.g. g = 0): the delay plays no part, so no step limit from it
        tau = 0.0
    h, m, n_steps, h_last = step_grid(tau, t_end, max_step)
    y0, hist_stage, hist_y, hist_f = _history_arrays(history, history_derivative, n, h, m)
    if m == 0:
        A0, A1 = A0 + A1, np.zeros_like(A1)
    dcols = np.flatnonzero(np.any(A1 != 0.0, axis=0)).astype(np.int64)
    A1c = np.ascontiguousarray(A1[:, dcols])
    MT = np.ascontiguousarray(step_matrix(A0, A1c, B, Cy, Cd, dcols, h).T)
    MT_last = np.ascontiguousarray(step_matrix(A0, A1c, B, Cy, Cd, dcols, h_last).T) if h_last > 0 else MT
    samples = Samples(out_t, np.zeros((out_t.size, Cy.shape[0])), np.zeros((out_t.size, n)))
    sq = np.zeros(Cy.shape[0])
    bound = float(bound) if math.isfinite(bound) else np.finfo(np.float64).max
    system, drive = LinearDde(A0, A1c, B, dcols), Drive(forces, omegas)
    past = HistoryGrid(y0, *(np.ascontiguousarray(a[..., dcols]) for a in (hist_stage, hist_y, hist_f)))
    count, t_reached, stopped = rk4_dde(
        system, drive, StepGrid(h, m, n_steps, h_last, MT, MT_last), past, delay_memory(system, drive, m, past),
        OutputMap(Cy + Cd @ A0, np.ascontiguousarray(Cd @ A1c), Cd @ B), samples, bound, sq)
    mean_square = sq / t_reached if t_reached > 0 else np.full_like(sq, np.nan)
    return DdeSolution(out_t[:count].copy(), samples.z[:count], samples.y[:count], mean_square, float(t_reached),
                       bool(stopped), h, m)
