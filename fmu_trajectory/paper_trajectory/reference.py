"""The reference trajectory of Section 4 (docs/mathematics.md section 1), analytic."""
import math


def paper_reference(t):
    """``(qd, qd', qd'')`` at time t: qd1 = 1.25 - 1.4 e^-t + 0.35 e^-4t, qd2 = 1.25 + e^-t - 0.25 e^-4t [rad]."""
    e1, e4 = math.exp(-t), math.exp(-4.0 * t)
    q_ref = [1.25 - 1.4 * e1 + 0.35 * e4, 1.25 + e1 - 0.25 * e4]
    dq_ref = [1.4 * e1 - 1.4 * e4, -e1 + e4]
    ddq_ref = [-1.4 * e1 + 5.6 * e4, e1 - 4.0 * e4]
    return q_ref, dq_ref, ddq_ref
