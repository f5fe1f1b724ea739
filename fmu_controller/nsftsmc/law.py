"""Comparison B: non-singular fast terminal SMC after Yang & Yang (IJRNC 2011), paper eqs. (43)-(45), with
known bounds (not adaptive); ``delta = 0`` is Fig. 18.  The formulas: docs/mathematics.md section 4."""
import math
from typing import NamedTuple

from fmu_controller.sliding_mode import sig
from fmu_common.linalg import left_sum, symmetric_eigenvalues
from fmu_common.traceable import choose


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
    """``(tau, S)`` of eq. (43) for n joints (docs/mathematics.md sections 4 and 6), from the nominal ``M0(q)``
    and ``bias0 = C0 q' + G0``; ``gains.Gamma1`` and ``Gamma2`` have one entry per joint."""
    e1 = [x - y for x, y in zip(q, q_ref)]
    e2 = [x - y for x, y in zip(dq, dq_ref)]
    S = [x1 + sig(x1, g1) + sig(x2, g2) for x1, x2, g1, g2 in zip(e1, e2, gains.Gamma1, gains.Gamma2)]
    rho = (gains.b0 + gains.b1 * math.sqrt(left_sum(x * x for x in q))
           + gains.b2 * math.sqrt(left_sum(x * x for x in dq))) / symmetric_eigenvalues(M0)[0]
    norm = math.sqrt(left_sum(x * x for x in S))
    unit = choose(norm == 0.0, lambda: 0.0, lambda: (rho + gains.z1) / (norm + gains.delta))
    v = [gains.z2 * s + unit * s - a + (1.0 + g1 * abs(x1) ** (g1 - 1.0)) * sig(x2, 2.0 - g2) / g2
         for s, a, x1, x2, g1, g2 in zip(S, ddq_ref, e1, e2, gains.Gamma1, gains.Gamma2)]
    tau = [b - left_sum(m * x for m, x in zip(row, v)) for b, row in zip(bias0, M0)]
    return tau, S
