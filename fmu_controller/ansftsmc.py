"""The ANSFTSMC law of Yang et al. (2022), Section 3, as pure functions (SPEC section 2).

Notation: ``sig^p(x) = |x|^p sign(x)``; e1 = q - qd, e2 = q' - qd' (eq. 5);
z = e2 + k1 e1.  The functions work on sequences of any length n except
:func:`control_torque`, whose nominal model is the two-link arm.

Deviations from the printed paper, each argued in SPEC section 2:

* ``Phi = [1, ||q||, ||q'||^2]``: the paper prints ``[1, ||x1||, ||x1||]``, which
  contradicts its own Assumption 1 (eq. 10).
* ``b_hat(0)`` is not given by the paper; the default here is 0.1 each.
* The switching function of (22) is ``sgn``; (39) uses ``tanh(S_i h_i)``, which is
  generalised here to ``tanh(S_i h_i / epsilon)`` (epsilon = 1 is (39)).
"""
import math
from typing import NamedTuple

from fmu_plant.dynamics import bias_torque, inertia_matrix

SIGN, TANH = 1, 2   # switching functions: sgn of (22), tanh of (39)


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


def sig(x, p):
    """``|x|^p sign(x)``; finite at x = 0 for every p > 0 (never computes |x|^(p-1))."""
    return math.copysign(abs(x) ** p, x) if x != 0.0 else 0.0


def sign(x):
    """sgn(x) with sgn(0) = 0."""
    return (x > 0.0) - (x < 0.0)


def sliding_surface(e1, e2, gains):
    """S of eq. (11): ``S_i = e1_i + k2 a / (2a - 1) sig^(2 - 1/a)(z_i)`` [rad]."""
    k1, k2, a = gains.k1, gains.k2, gains.a
    c = k2 * a / (2.0 * a - 1.0)
    return [x1 + c * sig(x2 + k1 * x1, 2.0 - 1.0 / a) for x1, x2 in zip(e1, e2)]


def surface_gain(e1, e2, gains):
    """Diagonal h of eq. (15): ``h_i = k2 |z_i|^(1 - 1/a)`` (>= 0, and 0 at z = 0)."""
    k1, k2, a = gains.k1, gains.k2, gains.a
    return [k2 * abs(x2 + k1 * x1) ** (1.0 - 1.0 / a) for x1, x2 in zip(e1, e2)]


def auxiliary_variable(e1, e2, gains):
    """Psi of eq. (16): ``Psi_i = (1/k2) sig^(1/a)(z_i) + k1 a / (2a - 1) z_i``.

    It satisfies ``h Psi = e2 + k1 S`` (eq. 17), which removes the singular
    ``h^-1`` that a direct derivation of the law (eq. 21) would contain.
    """
    k1, k2, a = gains.k1, gains.k2, gains.a
    c = k1 * a / (2.0 * a - 1.0)
    out = []
    for x1, x2 in zip(e1, e2):
        z = x2 + k1 * x1
        out.append(sig(z, 1.0 / a) / k2 + c * z)
    return out


def regressor(q, dq):
    """Phi = [1, ||q||, ||q'||^2] of the uncertainty bound, Assumption 1 (eq. 10)."""
    return [1.0, math.sqrt(sum(x * x for x in q)), sum(x * x for x in dq)]


def switching(x, function, epsilon):
    """``sgn(x)`` (eq. 22) or ``tanh(x / epsilon)`` (eq. 39 when epsilon = 1)."""
    return sign(x) if function == SIGN else math.tanh(x / epsilon)


def adaptive_gain_rate(hs_norm, phi, b_hat, gains):
    """``b_hat' = eta (||h S|| Phi - m b_hat)``, eq. (23)."""
    return [gains.eta * (hs_norm * f - gains.m * b) for f, b in zip(phi, b_hat)]


def adaptive_gain_update(hs_norm, phi, b_hat, gains, h):
    """b_hat after a step of length h with ``||h S||`` and Phi held (zero-order hold).

    Eq. (23) is then linear with constant forcing, so it is integrated exactly:
    ``b(t+h) = b e^(-eta m h) + (||hS|| Phi / m) (1 - e^(-eta m h))``.
    """
    decay = math.exp(-gains.eta * gains.m * h)
    return [b * decay + hs_norm * f / gains.m * (1.0 - decay) for f, b in zip(phi, b_hat)]


class LawOutput(NamedTuple):
    """Result of one evaluation of the law."""

    tau: list        #: joint torques [N m], eq. (22)/(39)
    S: list          #: sliding variable [rad], eq. (11)
    hs_norm: float   #: ||h S||, the driving term of the adaptive law (23)
    phi: list        #: regressor Phi


def control_torque(q, dq, q_ref, dq_ref, ddq_ref, b_hat, gains, nominal, function=SIGN, epsilon=1.0):
    """The torque of eq. (22) (``function=SIGN``) or (39) (``TANH``) for the two-link arm.

    ``tau = -M0 [F* + lambda1 S + lambda2 sig^gamma(S) + (b_hat . Phi) sw(S h)]`` with
    ``F* = F + Psi + k1 e2`` and ``F = -M0^-1 (C0 q' + G0) - qd''`` (eq. 6).  Multiplying
    out ``-M0 F`` gives ``C0 q' + G0 + M0 qd''``, so no inverse of M0 is needed.
    """
    e1 = [x - r for x, r in zip(q, q_ref)]
    e2 = [x - r for x, r in zip(dq, dq_ref)]
    S = sliding_surface(e1, e2, gains)
    h = surface_gain(e1, e2, gains)
    psi = auxiliary_variable(e1, e2, gains)
    phi = regressor(q, dq)
    b_phi = sum(b * f for b, f in zip(b_hat, phi))
    hs = [hi * si for hi, si in zip(h, S)]
    hs_norm = math.sqrt(sum(x * x for x in hs))
    k1, lambda1, lambda2, gamma = gains.k1, gains.lambda1, gains.lambda2, gains.gamma
    # v = -qd'' + Psi + k1 e2 + lambda1 S + lambda2 sig^gamma(S) + (b.Phi) sw(S h)
    v = [-a + p + k1 * x2 + lambda1 * s + lambda2 * sig(s, gamma) + b_phi * switching(x, function, epsilon)
         for a, p, x2, s, x in zip(ddq_ref, psi, e2, S, hs)]
    m11, m12, m22 = inertia_matrix(q[1], nominal)
    bias1, bias2 = bias_torque(q[0], q[1], dq[0], dq[1], nominal)
    tau = [bias1 - (m11 * v[0] + m12 * v[1]), bias2 - (m12 * v[0] + m22 * v[1])]
    return LawOutput(tau, S, hs_norm, phi)
