"""Time-domain response to the excitation ``F cos(omega t)`` (or a sum of such lines): histories, RMS, passive beside.

The driver of ``integrate``: it builds ``(A0, A1, B)`` and the output weights
from a model's generated kernels, samples the histories at a fixed rate, and
tabulates the RMS of every output, passive ``g = 0`` against delayed
feedback, with the reduction in percent.  RMS is the continuous
``sqrt((1/T) int_0^T x^2 dt)`` of the integrator's own solution, independent
of the sampling rate.  The scenario (duration, amplitude in the model's
excitation unit, frequency) is the caller's; the initial history is zero
unless given.  Several lines (engine orders: ``force`` and ``omega`` as
equal-length sequences) drive the integrator as one input
``u(t) = sum_j F_j cos(omega_j t)``, so the RMS is that of the whole response.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from halfcar_sym.core import limits
from halfcar_sym.core.errors import ModelError
from halfcar_sym.core.loader import Model
from halfcar_sym.core.params import ParameterError
from halfcar_sym.stability.feasibility import Feasibility, feasibility
from halfcar_sym.timedomain.integrate import DdeSolution, default_step, drive_lines, integrate, step_grid

#: Default sampling rate of the histories (Hz).
DEFAULT_RATE = 1000.0
#: A run stops when a state component (m, rad, m/s or rad/s) exceeds this in size.
DEFAULT_BOUND = 1.0e3


def output_weights(model: Model, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(Cy, Cd)`` with output ``k = (Cy y + Cd y')[k]`` on the first-order state ``y = [q, q']``.

    An order-0 output ``O[k] . q`` is a row of ``Cy`` on ``q``; order 1 a row of ``Cy`` on
    ``q'``; order 2 (an acceleration ``O[k] . q''``) a row of ``Cd`` on the second half of
    ``y'``, i.e. taken from the right-hand side.
    """
    k = model.kernels
    rows = np.asarray(k.output_matrix(p))
    n = k.N_DOF
    Cy = np.zeros((rows.shape[0], 2 * n))
    Cd = np.zeros((rows.shape[0], 2 * n))
    for row, order in enumerate(k.OUTPUT_ORDERS):
        if order == 0:
            Cy[row, :n] = rows[row]
        elif order == 1:
            Cy[row, n:] = rows[row]
        elif order == 2:
            Cd[row, n:] = rows[row]
        else:
            raise ModelError(f"output {k.OUTPUT_NAMES[row]}: derivative order {order} is not supported")
    return Cy, Cd


def sample_times(t_end: float, rate: float) -> np.ndarray:
    """``k / rate`` for ``k = 0, 1, ...`` up to ``t_end`` (s; ``t_end`` included when it is on the grid)."""
    count = sample_count(t_end, rate)
    limits.simulation(count, 0, runs=1, name=f"rate {rate:g} Hz over {t_end:g} s")
    return np.minimum(np.arange(count) / rate, t_end)


def sample_count(t_end: float, rate: float) -> int:
    """How many samples ``sample_times(t_end, rate)`` holds."""
    return math.floor(t_end * rate * (1.0 + 1e-12)) + 1


@dataclass(frozen=True)
class TimeHistory:
    """One simulated run: samples of every output and their continuous RMS.

    ``t`` (s) sample times reached; ``outputs[k, j]`` output ``output_names[j]`` at ``t[k]``
    (SI units ``output_units``); ``states[k]`` the state ``[q, q']``; ``rms`` the
    continuous RMS over ``[0, t_end]`` (``None`` if the run stopped); ``stopped_at`` (s)
    the time the state left the bound, else ``None``; ``step`` (s) and
    ``steps_per_delay`` of the integrator.
    """

    model: str
    gain: float
    delay: float
    t_end: float
    force: float | tuple[float, ...]  # excitation unit; a tuple for several lines
    omega: float | tuple[float, ...]  # rad/s, one per line
    t: np.ndarray
    outputs: np.ndarray
    states: np.ndarray
    output_names: tuple[str, ...]
    output_units: tuple[str, ...]
    rms: np.ndarray | None
    stopped_at: float | None
    step: float
    steps_per_delay: int

    def of(self, name: str) -> np.ndarray:
        """Samples of output ``name``."""
        return self.outputs[:, self.output_names.index(name)]

    def excitation_text(self) -> str:
        """The excitation as a formula: ``300 cos(50 t)``, or its lines joined by ``+``."""
        forces, omegas = drive_lines(self.force, self.omega)
        return " + ".join(f"{a:g} cos({w:.6g} t)" for a, w in zip(forces, omegas))

    def rms_dict(self) -> dict[str, float | None]:
        """``{output: RMS}`` (values ``None`` if the run stopped)."""
        if self.rms is None:
            return {n: None for n in self.output_names}
        return {n: float(v) for n, v in zip(self.output_names, self.rms)}


Lines = float | Sequence[float]


def simulate(model: Model, p: np.ndarray, g: float, tau: float, t_end: float, force: Lines,
             omega: Lines, rate: float = DEFAULT_RATE, history: np.ndarray | Callable | None = None,
             history_derivative: Callable | None = None, bound: float = DEFAULT_BOUND,
             max_step: float | None = None) -> TimeHistory:
    """Response to ``force cos(omega t)`` (excitation unit, rad/s) over ``[0, t_end]`` s at ``g``, delay ``tau`` (s).

    ``force`` and ``omega`` may be equal-length sequences: the excitation is then the sum of the lines.

    Samples at ``rate`` Hz; ``history``: zero (default), a constant state ``[q, q']`` or a
    function of ``t <= 0`` with ``history_derivative``.  ``max_step`` (s) defaults to
    ``integrate.default_step`` (about 1e-8 relative accuracy of the RMS).
    """
    forces, omegas = drive_lines(force, omega)
    for name, value in (("gain", g), ("delay", tau), ("t_end", t_end), ("rate", rate)):
        if not math.isfinite(value):
            raise ParameterError(f"{name} must be finite, got {value!r}")
    if tau < 0:
        raise ParameterError(f"delay {tau:g} s: the delay must be >= 0")
    if t_end <= 0:
        raise ParameterError(f"t_end {t_end:g} s must be > 0")
    if rate <= 0:
        raise ParameterError(f"rate {rate:g} Hz must be > 0")
    if not bound > 0:
        raise ParameterError(f"bound {bound:g} must be > 0")
    k = model.kernels
    A0, A1, B = k.first_order(float(g), p)
    Cy, Cd = output_weights(model, p)
    h_max = default_step(A0, A1, omegas) if max_step is None else float(max_step)
    check_steps(model, p, g, tau, t_end, omegas, max_step)
    out_t = sample_times(float(t_end), float(rate))
    one = forces.size == 1
    sol: DdeSolution = integrate(A0, A1, B, float(tau), float(t_end), forces, omegas, Cy, Cd, out_t,
                                 max_step=h_max, history=history, history_derivative=history_derivative, bound=bound)
    return TimeHistory(
        model=model.name, gain=float(g), delay=float(tau), t_end=float(t_end),
        force=float(forces[0]) if one else tuple(map(float, forces)),
        omega=float(omegas[0]) if one else tuple(map(float, omegas)), t=sol.t, outputs=sol.z, states=sol.y,
        output_names=tuple(k.OUTPUT_NAMES),
        output_units=tuple(k.OUTPUT_UNITS), rms=None if sol.stopped else sol.rms,
        stopped_at=sol.t_reached if sol.stopped else None, step=sol.step, steps_per_delay=sol.steps_per_delay,
    )


def check_steps(model: Model, p: np.ndarray, g: float, tau: float, t_end: float,
                omega: Lines, max_step: float | None = None, runs: int = 1) -> None:
    """``SizeLimitError`` if ``runs`` runs at ``(g, tau)`` over ``t_end`` s take too many steps (step <= delay)."""
    A0, A1, _ = model.kernels.first_order(float(g), p)
    h_max = default_step(A0, A1, omega) if max_step is None else float(max_step)
    _, _, n_steps, _ = step_grid(float(tau) if np.any(A1) else 0.0, float(t_end), h_max)
    limits.simulation(0, n_steps, runs, name=f"delay {tau:g} s over {t_end:g} s (the step is at most the delay)")


def reduction_percent(controlled: TimeHistory, passive: TimeHistory) -> dict[str, float | None]:
    """``100 (1 - rms_controlled / rms_passive)`` per output (``None`` if either run stopped or the passive is 0)."""
    out: dict[str, float | None] = {}
    for name in controlled.output_names:
        a, b = controlled.rms_dict()[name], passive.rms_dict()[name]
        out[name] = None if a is None or b is None or b == 0.0 else 100.0 * (1.0 - a / b)
    return out


@dataclass(frozen=True)
class Comparison:
    """Delayed feedback against passive on one scenario, with the stability verdict on ``(g, tau)``."""

    controlled: TimeHistory
    passive: TimeHistory | None
    verdict: Feasibility

    @property
    def stable(self) -> bool:
        return bool(self.verdict.feasible)

    @property
    def stopped_at(self) -> float | None:
        """First time a run (feedback, else passive) left the bound, else ``None``."""
        times = [r.stopped_at for r in (self.controlled, self.passive) if r is not None and r.stopped_at is not None]
        return min(times) if times else None

    def reduction(self) -> dict[str, float | None]:
        """Reduction of each RMS in percent (``None`` entries without a passive run)."""
        if self.passive is None:
            return {n: None for n in self.controlled.output_names}
        return reduction_percent(self.controlled, self.passive)

    def as_json(self) -> dict:
        """``{"rms", "passive_rms", "reduction_percent", "stable", "spectral_abscissa", "stopped_at"}``."""
        names = self.controlled.output_names
        return {
            "rms": self.controlled.rms_dict(),
            "passive_rms": self.passive.rms_dict() if self.passive is not None else {n: None for n in names},
            "reduction_percent": self.reduction(),
            "stable": self.stable,
            "spectral_abscissa": self.verdict.spectral_abscissa,
            "stopped_at": self.stopped_at,
        }


def compare(model: Model, p: np.ndarray, g: float, tau: float, t_end: float, force: Lines,
            omega: Lines, rate: float = DEFAULT_RATE, passive: bool = True, bound: float = DEFAULT_BOUND,
            verdict: Feasibility | None = None, max_step: float | None = None) -> Comparison:
    """Simulate ``(g, tau)`` and (unless ``passive`` is false) the passive ``g = 0``; same scenario, zero history.

    ``verdict`` (from ``feasibility.feasibility``) is computed if not given.
    """
    runs = 2 if passive else 1
    if t_end > 0 and rate > 0 and math.isfinite(t_end * rate) and tau >= 0:
        limits.simulation(sample_count(t_end, rate), 0, runs, name=f"rate {rate:g} Hz over {t_end:g} s, {runs} runs")
        check_steps(model, p, g, tau, t_end, omega, max_step)
    if verdict is None:
        verdict = feasibility(model, p, g, tau, compiled=False)
    controlled = simulate(model, p, g, tau, t_end, force, omega, rate, bound=bound, max_step=max_step)
    base = simulate(model, p, 0.0, 0.0, t_end, force, omega, rate, bound=bound, max_step=max_step) if passive else None
    return Comparison(controlled, base, verdict)


def table_rows(
    comparison: Comparison, order: Sequence[str] = ()
) -> list[tuple[str, str, float | None, float | None, float | None]]:
    """Rows ``(output, unit, passive RMS, feedback RMS, reduction %)``: the outputs named in ``order`` first, in it.

    The model's other outputs follow in the model's order.
    """
    c = comparison.controlled
    first = [n for n in order if n in c.output_names]
    names = first + [n for n in c.output_names if n not in first]
    passive = comparison.passive.rms_dict() if comparison.passive is not None else {}
    red = comparison.reduction()
    rms = c.rms_dict()
    return [(n, c.output_units[c.output_names.index(n)], passive.get(n), rms[n], red[n]) for n in names]
