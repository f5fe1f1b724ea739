"""The ANSFTSMC law of Yang et al. (2022), Section 3, for n joints, as pure functions on the nominal
``M0(q)`` and ``C0 q' + G0``; where it departs from the printed paper: docs/mathematics.md section 2."""
import math
import operator
from typing import NamedTuple

from fmu_common.linalg import left_sum
from fmu_common.traceable import choose
from fmu_controller.sliding_mode import sig

SIGN, TANH = 1, 2   # switching functions: sgn of (22), tanh of (39)
B_HAT_START = (0.1, 0.1, 0.1)   # b_hat(0): not given by the paper (docs/mathematics.md); must be > 0


class Gains(NamedTuple):
    """Design parameters of the law; defaults are the paper's Section 4 values."""

    k1: float = 2.5          #: surface gain on e1 in z = e2 + k1 e1 [1/s]
    k2: float = 2.0          #: surface gain, eq. (11)
    a: float = 5.0 / 3.0     #: surface exponent, a > 1, eq. (11)
    lambda1: float = 1.0     #: linear reaching gain, eq. (22)
    lambda2: float = 1.0     #: power reaching gain, eq. (22)
    gamma: float = 3.0 / 5.0  #: power reaching exponent, 0 < gamma < 1, eq. (22)
    eta: float = 0.1         #: adaptation gain, eq. (23)
    m: float = 0.001         #: sigma-modification (leakage) of the adaptive law, eq. (23)


def surface_constants(gains):
    """The gains as :func:`surface_terms` needs them, once per sample:
    ``(k1, 1/k2, 1 - 1/a, k2 a / (2a - 1), k1 a / (2a - 1), k2)``."""
    k1, k2, a = gains.k1, gains.k2, gains.a
    c = a / (2.0 * a - 1.0)
    return k1, 1.0 / k2, 1.0 - 1.0 / a, k2 * c, k1 * c, k2


def surface_terms(x1, x2, constants):
    """``(S_i, h_i, Psi_i)`` of one joint from its errors e1_i, e2_i and :func:`surface_constants`: eqs. (11),
    (15), (16), from one power of ``z = e2 + k1 e1``; no ``h^-1`` (eq. 17; docs/mathematics.md section 2)."""
    k1, inv_k2, power, c_surface, c_psi, k2 = constants
    z = x2 + k1 * x1
    p = abs(z) ** power
    return x1 + c_surface * z * p, k2 * p, choose(p, lambda: z / p * inv_k2, lambda: 0.0) + c_psi * z


def sliding_surface(e1, e2, gains):
    """S of eq. (11) for every joint [rad]."""
    constants = surface_constants(gains)
    return [surface_terms(x1, x2, constants)[0] for x1, x2 in zip(e1, e2)]


def surface_gain(e1, e2, gains):
    """Diagonal h of eq. (15) for every joint."""
    constants = surface_constants(gains)
    return [surface_terms(x1, x2, constants)[1] for x1, x2 in zip(e1, e2)]


def auxiliary_variable(e1, e2, gains):
    """Psi of eq. (16) for every joint."""
    constants = surface_constants(gains)
    return [surface_terms(x1, x2, constants)[2] for x1, x2 in zip(e1, e2)]


def regressor(q, dq):
    """Phi = [1, ||q||, ||q'||^2] of the uncertainty bound, Assumption 1 (eq. 10)."""
    return [1.0, math.sqrt(left_sum(map(operator.mul, q, q))), left_sum(map(operator.mul, dq, dq))]


def adaptive_gain_rate(hs_norm, phi, b_hat, gains):
    """``b_hat' = eta (||h S|| Phi - m b_hat)``, eq. (23)."""
    return [gains.eta * (hs_norm * f - gains.m * b) for f, b in zip(phi, b_hat)]


def adaptive_gain_update(hs_norm, phi, b_hat, gains, h):
    """b_hat after a step of length h with ``||h S||`` and Phi held: eq. (23) integrated exactly,
    ``b(t+h) = b e^(-eta m h) + (||hS|| Phi / m) (1 - e^(-eta m h))``."""
    decay = math.exp(-gains.eta * gains.m * h)
    return [b * decay + hs_norm * f / gains.m * (1.0 - decay) for f, b in zip(phi, b_hat)]


class LawOutput(NamedTuple):
    """Result of one evaluation of the law."""

    tau: list        #: joint torques [N m], eq. (22)/(39)
    S: list          #: sliding variable [rad], eq. (11)
    hs_norm: float   #: ||h S||, the driving term of the adaptive law (23)
    phi: list        #: regressor Phi


def control_torque(q, dq, q_ref, dq_ref, ddq_ref, b_hat, gains, M0, bias0, function=SIGN, epsilon=1.0):
    """The torque of eq. (22) (``function=SIGN``) or (39) (``TANH``) for n joints, from ``M0`` = M0(q) (n x n)
    and ``bias0`` = C0 q' + G0: multiplied out, no inverse of M0 (docs/mathematics.md section 2); the hot path."""
    k1, lambda1, lambda2, gamma = gains.k1, gains.lambda1, gains.lambda2, gains.gamma
    constants = surface_constants(gains)
    sign = function == SIGN
    phi = regressor(q, dq)                                     # eq. (10)
    b_phi = b_hat[0] * phi[0] + b_hat[1] * phi[1] + b_hat[2] * phi[2]
    S, hs, v = [], [], []
    for qi, dqi, ri, dri, ai in zip(q, dq, q_ref, dq_ref, ddq_ref):
        x1, x2 = qi - ri, dqi - dri                            # e1, e2 of eq. (5)
        s, h, psi = surface_terms(x1, x2, constants)           # eqs. (11), (15), (16)
        hsi = h * s
        sw = ((hsi > 0.0) - (hsi < 0.0)) if sign else math.tanh(hsi / epsilon)
        S.append(s)
        hs.append(hsi)
        v.append(-ai + psi + k1 * x2 + lambda1 * s + lambda2 * sig(s, gamma) + b_phi * sw)
    tau = [b - left_sum(map(operator.mul, row, v)) for b, row in zip(bias0, M0)]
    return LawOutput(tau, S, math.sqrt(left_sum(map(operator.mul, hs, hs))), phi)
