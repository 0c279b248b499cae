"""Code generation: SymPy expressions to numba kernel modules in ``generated/``.

The contract of a generated module ``generated/<model>.py``
------------------------------------------------------------

A generated module imports cmath, numpy, numba and ``halfcar_sym.runtime`` only.
Throughout, ``p`` is the float64 parameter array in the order of
``PARAM_NAMES`` (units ``PARAM_UNITS``), ``g`` the feedback gain in
``GAIN_UNIT``, ``tau`` the delay in s, ``s`` a complex Laplace variable in
1/s and ``w`` an angular frequency in rad/s.  ``n`` is ``N_DOF``, ``m`` the
number of outputs, ``dP``/``dQ`` are ``DEGREE_P``/``DEGREE_Q``.  It exposes,
and ``halfcar_sym.core.loader`` checks on loading:

Metadata (plain Python constants):

1. ``MODEL_NAME``: str, the model's name (``halfcar-paper``).
2. ``DESCRIPTION``: str, one line.
3. ``PARAM_NAMES``: tuple of str, the order of ``p``.
4. ``PARAM_UNITS``: tuple of str, one per parameter.
5. ``PARAM_DEFAULTS``: tuple of float, one per parameter, in those units.
6. ``PARAM_CONSTRAINTS``: tuple of str (``> 0``, ``>= 0``, ``any``), one per parameter.
7. ``PARAM_DESCRIPTIONS``: tuple of str, one per parameter.
8. ``COORDINATES``: tuple of str, the ``n`` generalised coordinates q.
9. ``COORDINATE_UNITS``: tuple of str, one per coordinate.
10. ``OUTPUT_NAMES``: tuple of str, the ``m`` outputs.
11. ``OUTPUT_UNITS``: tuple of str, one per output.
12. ``OUTPUT_ORDERS``: tuple of int, output k is the ORDER[k]-th time derivative of a row of q.
13. ``OUTPUT_DESCRIPTIONS``: tuple of str, one per output.
14. ``EXCITATION``: str, the name of the excitation u.
15. ``EXCITATION_UNIT``: str.
16. ``GAIN_UNIT``: str, the unit of g.
17. ``FEEDBACK``: str, the feedback law in words.
18. ``N_DOF``: int, ``n = len(COORDINATES)``.
19. ``DEGREE_P``: int, degree of P(s).
20. ``DEGREE_Q``: int, degree of Q(s).
21. ``P_SYMBOLIC``: tuple of ``dP + 1`` str, SymPy text of P's coefficients, highest degree first.
22. ``Q_SYMBOLIC``: tuple of ``dQ + 1`` str, likewise for Q.
23. ``P_LATEX``: tuple of ``dP + 1`` str, LaTeX of P's coefficients.
24. ``Q_LATEX``: tuple of ``dQ + 1`` str.
25. ``P_PRETTY``: tuple of ``dP + 1`` str, SymPy's ASCII pretty print.
26. ``Q_PRETTY``: tuple of ``dQ + 1`` str.
27. ``RUNTIME_VERSION``: int, the ``halfcar_sym.runtime.VERSION`` the module was generated against.

Kernels used by the analyses ("plain": Python, runs once per analysis on
Python floats; "njit": compiled by numba, ``cache=True``):

28. ``char_coeffs(p) -> (P, Q)`` plain: float64 arrays of ``dP + 1`` and
    ``dQ + 1`` coefficients, highest degree first, det A(s) = P(s) + g e^{-s tau} Q(s).
    Every stability analysis (chart, margin, routh, abscissa, crossing) works on these.
29. ``char_det_ds(s, g, tau, p) -> (D, dD)`` njit: complex det A(s) and d/ds det A(s)
    (Newton's method in ``stability.roots`` and ``stability.crossing``).
30. ``matrices(p) -> (M, C, K, Kd, b)`` plain: float64 (n, n) x 4 and (n,) of
    M q'' + C q' + K q + g Kd q(t - tau) = b u.
31. ``first_order(g, p) -> (A0, A1, B)`` plain: float64 (2n, 2n), (2n, 2n), (2n,) of
    y' = A0 y + A1 y(t - tau) + B u, y = [q, q'] (``timedomain``, ``stability.roots``).
32. ``output_matrix(p) -> O`` plain: float64 (m, n), output k = d^ORDER[k]/dt^ORDER[k] (O[k] . q).
33. ``transfer_coeffs(p) -> (NP, NQ)`` plain: float64 (m, N) numerator coefficients,
    highest first, of output k's transfer (NP[k] + E NQ[k]) / (P + E Q), E = g e^{-s tau}.
34. ``frf(w, g, tau, p) -> H`` plain: complex128 (m, len(w)), H[k, j] at s = i w[j]
    in (output unit) / (excitation unit); nan at a pole, never an error (``response``).
35. ``frf_from_coeffs(w, g, tau, P, Q, NP, NQ) -> H`` njit: ``frf`` from the coefficient arrays
    (from ``halfcar_sym.runtime``, shared by all models).

Oracles (kernels only the tests call):

36. ``char_det(s, g, tau, p) -> D`` njit: complex det A(s).
37. ``re_im(w, p) -> (PR, PI, QR, QI)`` njit: floats, P(i w) = PR + i PI, Q(i w) = QR + i QI.
38. ``cos_sin(g, w, p) -> (F1, F2)`` njit: floats, the paper's eq. (5): on a crossing
    cos(w tau) = F1 and sin(w tau) = F2.
39. ``crossing_coeffs(g, p) -> c`` njit: float64 (dP + 1,) coefficients in z = w^2 of
    |P(i w)|^2 - g^2 |Q(i w)|^2, highest degree first.
40. ``rhs(y, yd, u, g, p, out) -> out`` njit: writes y' = A0 y + A1 yd + B u into ``out`` (2n,).
41. ``transfer(s, g, tau, p, out) -> out`` plain: writes the m complex transfer values at s into ``out``.
42. ``transfer_from_coeffs(s, g, tau, P, Q, NP, NQ, out) -> out`` njit: ``transfer`` from the
    coefficient arrays (from ``halfcar_sym.runtime``).

Why oracles: each is the symbolic expansion (SymPy, then common
subexpressions) of a quantity the analyses compute numerically from
``char_coeffs`` or ``first_order`` — e.g. ``stability.crossing`` forms
|P|^2 - g^2 |Q|^2 from P and Q once per parameter set and reuses it for every
gain, and the integrator multiplies ``first_order``'s matrices.  Doing it once
numerically is faster (no per-gain kernel, nothing more for numba to compile at
a command's start) and keeps one route in the analyses; the expansions are a
second, independent route the tests compare it with.  No command compiles them.
"""

from __future__ import annotations

#: Metadata constants of a generated module and the Python type of each (items 1-27 above).
METADATA: tuple[tuple[str, type], ...] = (
    ("MODEL_NAME", str),
    ("DESCRIPTION", str),
    ("PARAM_NAMES", tuple),
    ("PARAM_UNITS", tuple),
    ("PARAM_DEFAULTS", tuple),
    ("PARAM_CONSTRAINTS", tuple),
    ("PARAM_DESCRIPTIONS", tuple),
    ("COORDINATES", tuple),
    ("COORDINATE_UNITS", tuple),
    ("OUTPUT_NAMES", tuple),
    ("OUTPUT_UNITS", tuple),
    ("OUTPUT_ORDERS", tuple),
    ("OUTPUT_DESCRIPTIONS", tuple),
    ("EXCITATION", str),
    ("EXCITATION_UNIT", str),
    ("GAIN_UNIT", str),
    ("FEEDBACK", str),
    ("N_DOF", int),
    ("DEGREE_P", int),
    ("DEGREE_Q", int),
    ("P_SYMBOLIC", tuple),
    ("Q_SYMBOLIC", tuple),
    ("P_LATEX", tuple),
    ("Q_LATEX", tuple),
    ("P_PRETTY", tuple),
    ("Q_PRETTY", tuple),
    ("RUNTIME_VERSION", int),
)

#: Kernels the analyses call: name and arguments (items 28-35 above).
KERNELS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("char_coeffs", ("p",)),
    ("char_det_ds", ("s", "g", "tau", "p")),
    ("matrices", ("p",)),
    ("first_order", ("g", "p")),
    ("output_matrix", ("p",)),
    ("transfer_coeffs", ("p",)),
    ("frf", ("w", "g", "tau", "p")),
    ("frf_from_coeffs", ("w", "g", "tau", "P", "Q", "NP", "NQ")),
)

#: Kernels only the tests call, as independent routes to what the analyses compute (items 36-42 above).
ORACLES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("char_det", ("s", "g", "tau", "p")),
    ("re_im", ("w", "p")),
    ("cos_sin", ("g", "w", "p")),
    ("crossing_coeffs", ("g", "p")),
    ("rhs", ("y", "yd", "u", "g", "p", "out")),
    ("transfer", ("s", "g", "tau", "p", "out")),
    ("transfer_from_coeffs", ("s", "g", "tau", "P", "Q", "NP", "NQ", "out")),
)
