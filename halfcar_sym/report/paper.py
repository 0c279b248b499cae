"""The source paper: its published claims as printed, and the choices the commands reproducing it default to.

Wang, Ren, Zhang, "Research on time-delay vibration damping control of three
degrees half-vehicle suspension system in idle condition", IJEART 3(4), 2017.

Only the report (``halfcar_sym.report``) and the command-line layer read this
module: the analyses take every model-specific choice as an argument.
"""

from __future__ import annotations

#: The models of the paper: for these the commands default to the paper's objective and mark its point.
MODELS = ("halfcar", "halfcar-paper")

#: Degree the paper gives its characteristic polynomial (``a10 s^10 + ... + b e^{-tau s}``).
CLAIMED_DEGREE = 10

#: Routh-Hurwitz at ``tau = 0``: stable for ``g > ROUTH_LOWER_BOUND`` (N/m).
ROUTH_LOWER_BOUND = -150000.0

#: Fig. 2, critical stability curve: axis ranges of |g| (N/m) and tau (s) as drawn.
FIG2_GAIN_RANGE = (0.8e5, 2.4e5)
FIG2_DELAY_RANGE = (0.02, 0.11)

#: Objective of eq. (7): J = c1 H_Xc + c2 H_theta, the outputs and their weights.
OBJECTIVE_OUTPUTS = ("body_displacement", "pitch_angle")
WEIGHTS = (0.3, 0.7)

#: Published optimum from the MATLAB Optimization Toolbox: gain (N/m), delay (s).
OPTIMUM_GAIN = -155000.0
OPTIMUM_DELAY = 0.02

#: Time-domain study: f_d = FORCE cos(OMEGA t) N on the engine over 0..T_END s.
FORCE = 300.0
OMEGA = 50.0
T_END = 5.0

#: Table 2, RMS values: (passive, time-delay feedback, reduction in percent), SI units, in the paper's row order.
TABLE_2 = {
    "body_acceleration": (0.478, 0.172, 64.0),
    "pitch_acceleration": (7.79e-3, 2.85e-3, 63.4),
    "body_displacement": (1.95e-3, 0.68e-3, 65.1),
    "pitch_angle": (1.49e-4, 0.58e-4, 61.1),
    "engine_displacement": (1.62e-3, 0.70e-3, 56.8),
}
