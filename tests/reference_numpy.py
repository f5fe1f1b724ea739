"""An independent numpy formulation of the paper's arm and ANSFTSMC law, for the tests.

Written from the paper's matrix form, not from the project's code: M, C, G as
arrays, F = -M0^-1 (C0 q' + G0) - qd'' with a linear solve, the control law
exactly as printed in (22)/(39), and h as a diagonal matrix.
"""
import numpy as np

TRUE = dict(m1=0.5, m2=1.5, l1=1.0, l2=0.8, J1=5.0, J2=5.0, g=9.8)
NOMINAL = dict(TRUE, m1=0.4, m2=1.2)
PAPER_GAINS = dict(k1=2.5, k2=2.0, a=5 / 3, lambda1=1.0, lambda2=1.0, gamma=0.6, eta=0.1, m=0.001)


def M(q, p):
    c2 = np.cos(q[1])
    m11 = (p["m1"] + p["m2"]) * p["l1"] ** 2 + p["m2"] * p["l2"] ** 2 + 2 * p["m2"] * p["l1"] * p["l2"] * c2 + p["J1"]
    m12 = p["m2"] * p["l2"] ** 2 + p["m2"] * p["l1"] * p["l2"] * c2
    m22 = p["m2"] * p["l2"] ** 2 + p["J2"]
    return np.array([[m11, m12], [m12, m22]])


def C(q, dq, p):
    w = p["m2"] * p["l1"] * p["l2"] * np.sin(q[1])
    return np.array([[-w * dq[1], -w * (dq[0] + dq[1])], [w * dq[0], 0.0]])


def G(q, p):
    g2 = p["m2"] * p["l2"] * p["g"] * np.cos(q[0] + q[1])
    return np.array([(p["m1"] + p["m2"]) * p["l1"] * p["g"] * np.cos(q[0]) + g2, g2])


def disturbance(t):
    return np.array([2 * np.sin(t) + 0.5 * np.sin(200 * np.pi * t), np.cos(2 * t) + 0.5 * np.sin(200 * np.pi * t)])


def arm_rhs(t, x, tau, p=TRUE, with_disturbance=True):
    q, dq = x[:2], x[2:4]
    d = disturbance(t) if with_disturbance else 0.0
    ddq = np.linalg.solve(M(q, p), tau + d - C(q, dq, p) @ dq - G(q, p))
    return np.concatenate([dq, ddq])


def sig(x, p):
    return np.abs(x) ** p * np.sign(x)


def reference(t):
    e1, e4 = np.exp(-t), np.exp(-4 * t)
    return (np.array([1.25 - 1.4 * e1 + 0.35 * e4, 1.25 + e1 - 0.25 * e4]),
            np.array([1.4 * e1 - 1.4 * e4, -e1 + e4]),
            np.array([-1.4 * e1 + 5.6 * e4, e1 - 4 * e4]))


def ansftsmc(q, dq, qd, dqd, ddqd, b_hat, gains=PAPER_GAINS, nominal=NOMINAL, switching="sign", epsilon=1.0):
    """Return (tau, S, ||h S||, Phi) of eqs. (11), (15), (16), (22)/(39)."""
    k1, k2, a = gains["k1"], gains["k2"], gains["a"]
    e1, e2 = q - qd, dq - dqd
    z = e2 + k1 * e1
    S = e1 + k2 * a / (2 * a - 1) * sig(z, 2 - 1 / a)
    h = np.diag(k2 * np.abs(z) ** (1 - 1 / a))
    Psi = sig(z, 1 / a) / k2 + k1 * a / (2 * a - 1) * z
    M0 = M(q, nominal)
    F = -np.linalg.solve(M0, C(q, dq, nominal) @ dq + G(q, nominal)) - ddqd
    F_star = F + Psi + k1 * e2
    Phi = np.array([1.0, np.linalg.norm(q), np.linalg.norm(dq) ** 2])
    hS = h @ S
    sw = np.sign(hS) if switching == "sign" else np.tanh(hS / epsilon)
    tau = -M0 @ (F_star + gains["lambda1"] * S + gains["lambda2"] * sig(S, gains["gamma"]) + (b_hat @ Phi) * sw)
    return tau, S, np.linalg.norm(hS), Phi


def nstsmc(q, dq, qd, dqd, ddqd, C1=(2.5, 2.5), mu1=3.0, mu2=5.0, b=(2.0, 0.5, 0.3), nominal=NOMINAL,
           printed=False, regularization=1e-9):
    """Feng et al. 2002 (paper eqs. 41-42), with Feng's gain on u1 unless ``printed``."""
    r = mu2 / mu1
    C1 = np.diag(C1)
    e1, e2 = q - qd, dq - dqd
    s = e1 + C1 @ sig(e2, r)
    M0 = M(q, nominal)
    M0_inv = np.linalg.inv(M0)
    tau0 = C(q, dq, nominal) @ dq + G(q, nominal) + M0 @ ddqd
    u0 = -(1 / r) * M0 @ np.linalg.inv(C1) @ sig(e2, 2 - r)
    if printed:
        w = (s @ C1 @ np.diag(np.abs(e2) ** (r - 1)) @ M0_inv)
        u1 = -(1 / r) * w / (np.linalg.norm(w) + regularization)
    else:
        A = r * C1 @ np.diag(np.abs(e2) ** (r - 1)) @ M0_inv
        w = s @ A
        rho = b[0] + b[1] * np.linalg.norm(q) + b[2] * np.linalg.norm(dq) ** 2
        u1 = -w * np.linalg.norm(s) * np.linalg.norm(A, 2) * rho / (w @ w + regularization)
    return tau0 + u0 + u1, s


def nsftsmc(q, dq, qd, dqd, ddqd, Gamma1=(2.0, 2.0), Gamma2=(5 / 3, 5 / 3), z1=1.0, z2=2.0, delta=0.01,
            b=(2.0, 0.5, 0.3), nominal=NOMINAL):
    """After Yang & Yang 2011 (paper eqs. 43-45)."""
    G1, G2 = np.array(Gamma1), np.array(Gamma2)
    e1, e2 = q - qd, dq - dqd
    S = e1 + sig(e1, G1) + sig(e2, G2)
    M0 = M(q, nominal)
    F = -np.linalg.solve(M0, C(q, dq, nominal) @ dq + G(q, nominal)) - ddqd
    rho = np.linalg.norm(np.linalg.inv(M0), 2) * (b[0] + b[1] * np.linalg.norm(q) + b[2] * np.linalg.norm(dq))
    unit = S / (np.linalg.norm(S) + delta) if np.linalg.norm(S) > 0 else np.zeros(2)
    correction = np.linalg.inv(np.diag(G2)) @ (np.eye(2) + np.diag(G1) @ np.diag(np.abs(e1) ** (G1 - 1))) @ sig(e2, 2 - G2)
    tau = -M0 @ (z2 * S + (rho + z1) * unit + F + correction)
    return tau, S


# ---- the n-joint laws (docs/mathematics.md section 6): the nominal model given as M0(q) and C0 q' + G0 -------------

def ansftsmc_n(q, dq, qd, dqd, ddqd, b_hat, g, M, bias, switching, epsilon):
    """Eqs. (5), (11), (15), (16), (22)/(39) in matrix form, h as a diagonal matrix: (tau, S, ||h S||, Phi)."""
    e1, e2 = q - qd, dq - dqd
    z = e2 + g["k1"] * e1
    S = e1 + g["k2"] * g["a"] / (2 * g["a"] - 1) * sig(z, 2 - 1 / g["a"])
    h = np.diag(g["k2"] * np.abs(z) ** (1 - 1 / g["a"]))
    psi = sig(z, 1 / g["a"]) / g["k2"] + g["k1"] * g["a"] / (2 * g["a"] - 1) * z
    phi = np.array([1.0, np.linalg.norm(q), np.linalg.norm(dq) ** 2])
    F = -np.linalg.solve(M, bias) - ddqd
    sw = np.sign(h @ S) if switching == 1 else np.tanh(h @ S / epsilon)
    tau = -M @ (F + psi + g["k1"] * e2 + g["lambda1"] * S + g["lambda2"] * sig(S, g["gamma"]) + (b_hat @ phi) * sw)
    return tau, S, np.linalg.norm(h @ S), phi


def nstsmc_n(q, dq, qd, dqd, ddqd, c1, mu1, mu2, b, M, bias, printed=False, regularization=1e-9):
    """Eqs. (41)-(42): Feng's switching gain (docs/mathematics.md section 3), A = r C1 diag(|e2|^(r-1)) M0^-1, w = A^T s;
    or the printed unit vector -(1/r) w / ||w|| with w = (C1 diag(|e2|^(r-1)) M0^-1)^T s."""
    r = mu2 / mu1
    e1, e2 = q - qd, dq - dqd
    s = e1 + c1 * sig(e2, r)
    B = np.diag(c1 * np.abs(e2) ** (r - 1)) @ np.linalg.inv(M)
    if printed:
        w = B.T @ s
        u1 = -(1 / r) * w / (np.linalg.norm(w) + regularization)
    else:
        A = r * B
        w = A.T @ s
        rho = b[0] + b[1] * np.linalg.norm(q) + b[2] * np.linalg.norm(dq) ** 2
        u1 = -w * np.linalg.norm(s) * np.linalg.norm(A, 2) * rho / (w @ w + regularization)
    return bias + M @ ddqd - M @ (sig(e2, 2 - r) / c1) / r + u1, s


def nsftsmc_n(q, dq, qd, dqd, ddqd, g1, g2, z1, z2, delta, b, M, bias):
    """Eq. (43) (docs/mathematics.md section 4): rho = ||M0^-1|| (b0 + b1 ||q|| + b2 ||q'||), spectral norm; S / ||S|| = 0 at S = 0."""
    e1, e2 = q - qd, dq - dqd
    S = e1 + sig(e1, g1) + sig(e2, g2)
    rho = np.linalg.norm(np.linalg.inv(M), 2) * (b[0] + b[1] * np.linalg.norm(q) + b[2] * np.linalg.norm(dq))
    F = -np.linalg.solve(M, bias) - ddqd
    unit = S / (np.linalg.norm(S) + delta) if np.linalg.norm(S) > 0 else np.zeros_like(S)
    return -M @ (z2 * S + (rho + z1) * unit + F + (1 + g1 * np.abs(e1) ** (g1 - 1)) * sig(e2, 2 - g2) / g2), S


def random_spd(rng, n, condition=30.0):
    """A random symmetric positive definite n x n matrix with eigenvalues in [1, condition]."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return Q @ np.diag(rng.uniform(1.0, condition, n)) @ Q.T
