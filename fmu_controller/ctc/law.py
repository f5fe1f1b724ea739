"""Computed-torque control (CTC), the textbook baseline: the nominal model's inverse dynamics with a PD
correction on the tracking error (docs/mathematics.md section 5)."""
import operator
from typing import NamedTuple

from fmu_common.linalg import left_sum


class CTCGains(NamedTuple):
    """Gains, one per joint; the defaults put both poles of each joint at -10 rad/s."""

    Kp: tuple = (100.0, 100.0)   #: proportional gain [1/s^2]
    Kd: tuple = (20.0, 20.0)     #: derivative gain [1/s]: 2 sqrt(Kp), critically damped


def control_torque(q, dq, q_ref, dq_ref, ddq_ref, gains, M0, bias0):
    """``(tau, e1)`` for n joints from the nominal ``M0(q)`` and ``bias0 = C0 q' + G0``; ``e1 = q - qd``
    (what the controller FMUs output as S)."""
    e1 = [x - r for x, r in zip(q, q_ref)]
    a = [ai - kd * (dx - dr) - kp * x1
         for ai, kd, dx, dr, kp, x1 in zip(ddq_ref, gains.Kd, dq, dq_ref, gains.Kp, e1)]
    tau = [b + left_sum(map(operator.mul, row, a)) for b, row in zip(bias0, M0)]
    return tau, e1
