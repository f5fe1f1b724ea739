"""Comparison B: non-singular fast terminal SMC after Yang & Yang (IJRNC 2011); paper eqs. (43)-(45).

``S = e1 + sig^Gamma1(e1) + sig^Gamma2(e2)`` and
``tau = -M0 [z2 S + (rho + z1) S / (||S|| + delta) + F + Gamma2^-1 (I + Gamma1 diag(|e1|^(Gamma1-1))) sig^(2-Gamma2)(e2)]``
with ``F = -M0^-1 (C0 q' + G0) - qd''`` and ``rho = ||M0^-1|| (b0 + b1 ||q|| + b2 ||q'||)``
(spectral norm).  The bounds b are known: this controller is not adaptive.
``delta = 0`` (Fig. 18) makes ``S / ||S||`` a unit vector; it is taken as 0 at S = 0.
"""
import math
from typing import NamedTuple

from fmu_controller.sliding_mode import sig
from fmu_common.linalg import symmetric_eigenvalues


class NSFTSMCGains(NamedTuple):
    """Design parameters; defaults from the paper's Comparison B, eqs. (44)-(45)."""

    Gamma1: tuple = (2.0, 2.0)             #: diagonal of Gamma1
    Gamma2: tuple = (5.0 / 3.0, 5.0 / 3.0)  #: diagonal of Gamma2, 1 < Gamma2 < 2
    z1: float = 1.0                         #: varsigma_1
    z2: float = 2.0                         #: varsigma_2
    delta: float = 0.01                     #: boundary of the unit-vector term
    b0: float = 2.0
    b1: float = 0.5
    b2: float = 0.3


def control_torque(q, dq, q_ref, dq_ref, ddq_ref, gains, M0, bias0):
    """``(tau, S)`` of eq. (43) for n joints (docs/mathematics.md section 6), from the nominal ``M0(q)`` and
    ``bias0 = C0 q' + G0``; ``gains.Gamma1`` and ``Gamma2`` have one entry per joint.
    ``||M0^-1||`` (spectral norm) is ``1 / lambda_min(M0)``, M0 being symmetric positive definite."""
    e1 = [x - y for x, y in zip(q, q_ref)]
    e2 = [x - y for x, y in zip(dq, dq_ref)]
    S = [x1 + sig(x1, g1) + sig(x2, g2) for x1, x2, g1, g2 in zip(e1, e2, gains.Gamma1, gains.Gamma2)]
    rho = (gains.b0 + gains.b1 * math.sqrt(sum(x * x for x in q)) + gains.b2 * math.sqrt(sum(x * x for x in dq))) \
        / symmetric_eigenvalues(M0)[0]
    norm = math.sqrt(sum(x * x for x in S))
    unit = 0.0 if norm == 0.0 else (rho + gains.z1) / (norm + gains.delta)
    v = [gains.z2 * s + unit * s - a + (1.0 + g1 * abs(x1) ** (g1 - 1.0)) * sig(x2, 2.0 - g2) / g2
         for s, a, x1, x2, g1, g2 in zip(S, ddq_ref, e1, e2, gains.Gamma1, gains.Gamma2)]
    tau = [b - sum(m * x for m, x in zip(row, v)) for b, row in zip(bias0, M0)]
    return tau, S
