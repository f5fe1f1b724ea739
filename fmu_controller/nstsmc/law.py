"""Comparison A: the non-singular terminal SMC of Feng, Yu, Man (Automatica 2002), paper eqs. (41)-(42):
Feng's switching gain (``FENG``) or the paper's printed unit vector (``PRINTED``; docs/mathematics.md section 3)."""
import math
from typing import NamedTuple

from fmu_controller.sliding_mode import sig
from fmu_common.linalg import inverse_spd, left_sum
from fmu_common.linalg import spectral_norm as spectral_norm_n

FENG, PRINTED = 1, 2   # switching term: Feng 2002 with its gain, or the paper's printed unit vector


class NSTSMCGains(NamedTuple):
    """Design parameters; defaults from the paper's Comparison A and the bound of Comparison B."""

    C1: tuple = (2.5, 2.5)   #: diagonal of C1 in the surface
    mu1: float = 3.0         #: r = mu2 / mu1
    mu2: float = 5.0
    b0: float = 2.0          #: uncertainty bound rho = b0 + b1 ||q|| + b2 ||q'||^2
    b1: float = 0.5
    b2: float = 0.3
    regularization: float = 1e-9   #: added to ||w||^2 (Feng) or ||w|| (printed) against w = 0


def control_torque(q, dq, q_ref, dq_ref, ddq_ref, gains, M0, bias0, form=FENG):
    """``(tau, s)`` of eqs. (41)-(42) for n joints (docs/mathematics.md section 6), from the nominal ``M0(q)`` and
    ``bias0 = C0 q' + G0``; ``gains.C1`` has one entry per joint."""
    r = gains.mu2 / gains.mu1
    c1 = gains.C1
    e1 = [x - y for x, y in zip(q, q_ref)]
    e2 = [x - y for x, y in zip(dq, dq_ref)]
    s = [x1 + c * sig(x2, r) for x1, x2, c in zip(e1, e2, c1)]
    tau0 = [b + left_sum(m * a for m, a in zip(row, ddq_ref)) for b, row in zip(bias0, M0)]
    v = [sig(x2, 2.0 - r) / c for x2, c in zip(e2, c1)]
    u0 = [-left_sum(m * x for m, x in zip(row, v)) / r for row in M0]
    inverse = inverse_spd(M0)
    # B = C1 diag(|e2|^(r-1)) M0^-1, row i scaled by d_i
    d = [c * abs(x2) ** (r - 1.0) for c, x2 in zip(c1, e2)]
    b_matrix = [[di * x for x in row] for di, row in zip(d, inverse)]
    w_printed = [left_sum(s[i] * b_matrix[i][j] for i in range(len(s))) for j in range(len(s))]   # B^T s
    if form == PRINTED:
        norm = math.sqrt(left_sum(x * x for x in w_printed)) + gains.regularization
        u1 = [-x / (r * norm) for x in w_printed]
    else:
        w = [r * x for x in w_printed]                     # w = A^T s with A = r B
        rho = gains.b0 + gains.b1 * math.sqrt(left_sum(x * x for x in q)) + gains.b2 * left_sum(x * x for x in dq)
        scale = (math.sqrt(left_sum(x * x for x in s)) * r * spectral_norm_n(b_matrix) * rho
                 / (left_sum(x * x for x in w) + gains.regularization))
        u1 = [-x * scale for x in w]
    return [x + y + z for x, y, z in zip(tau0, u0, u1)], s
