"""The ANSFTSMC law (pure Python) against the maths and an independent numpy formulation."""
import math
import random

import numpy as np
import pytest

from fmu_controller.ansftsmc.law import (B_HAT_START, SIGN, TANH, Gains, adaptive_gain_rate,
                                         adaptive_gain_update, auxiliary_variable, control_torque,
                                         regressor, sig, sliding_surface, surface_gain)
from fmu_plant.two_link_arm.dynamics import ArmConstants, NOMINAL_ARM, mass_matrix_and_bias
import reference_numpy as ref

GAINS = Gains()

NOMINAL = ArmConstants.of(NOMINAL_ARM)


def nominal(q, dq):
    """M0(q) and C0 q' + G0 of the two-link arm's nominal model, as ANSFTSMC.fmu gives the law."""
    return mass_matrix_and_bias(list(q), list(dq), NOMINAL)


def random_states(n, seed):
    rng = random.Random(seed)
    for _ in range(n):
        yield ([rng.uniform(-3, 3) for _ in range(2)], [rng.uniform(-5, 5) for _ in range(2)],
               [rng.uniform(-3, 3) for _ in range(2)], [rng.uniform(-5, 5) for _ in range(2)],
               [rng.uniform(-10, 10) for _ in range(2)], [rng.uniform(0.01, 3) for _ in range(3)])


def test_identity_17_h_psi_equals_e2_plus_k1_s():
    rng = random.Random(17)
    for _ in range(2000):
        gains = Gains(k1=rng.uniform(0.5, 5), k2=rng.uniform(0.5, 5), a=rng.uniform(1.05, 3))
        e1 = [rng.uniform(-2, 2) for _ in range(3)]   # the law is written for any n
        e2 = [rng.uniform(-4, 4) for _ in range(3)]
        h = surface_gain(e1, e2, gains)
        psi = auxiliary_variable(e1, e2, gains)
        S = sliding_surface(e1, e2, gains)
        for hi, pi, x2, si in zip(h, psi, e2, S):
            assert hi * pi == pytest.approx(x2 + gains.k1 * si, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("function", [SIGN, TANH])
def test_torque_finite_at_z_zero_and_at_zero_error(function):
    q, dq, ddq = [0.75, -0.3], [0.5, 1.1], [0.2, -0.5]
    b_hat = [0.1, 0.1, 0.1]
    # z = e2 + k1 e1 = 0 exactly on joint 1 only (binary-exact values), with e1 != 0: h_1 = 0 there,
    # the singular point of (21)
    e1 = [0.25, 0.05]
    q_z = [q[0] + e1[0], q[1] + e1[1]]
    dq_z = [dq[0] - GAINS.k1 * e1[0], dq[1] + 0.3]
    assert (dq_z[0] - dq[0]) + GAINS.k1 * (q_z[0] - q[0]) == 0.0
    law = control_torque(q_z, dq_z, q, dq, ddq, b_hat, GAINS, *nominal(q_z, dq_z), function)
    assert all(math.isfinite(x) for x in law.tau + law.S)
    assert law.S[0] == 0.25          # S_1 = e1_1 + c sig(0) (eq. 11)
    assert surface_gain([e1[0]], [-GAINS.k1 * e1[0]], GAINS) == [0.0]
    # e1 = e2 = 0: S = 0, h = 0; the torque is the nominal inverse dynamics
    law = control_torque(q, dq, q, dq, ddq, b_hat, GAINS, *nominal(q, dq), function)
    expected = ref.M(np.array(q), ref.NOMINAL) @ np.array(ddq) + ref.C(np.array(q), np.array(dq), ref.NOMINAL) @ np.array(dq) \
        + ref.G(np.array(q), ref.NOMINAL)
    assert law.S == [0.0, 0.0] and law.hs_norm == 0.0
    np.testing.assert_allclose(law.tau, expected, rtol=1e-13)


@pytest.mark.parametrize("function, name, epsilon", [(SIGN, "sign", 1.0), (TANH, "tanh", 1.0), (TANH, "tanh", 0.05)])
def test_law_matches_numpy_formulation(function, name, epsilon):
    for q, dq, qd, dqd, ddqd, b_hat in random_states(500, 22):
        law = control_torque(q, dq, qd, dqd, ddqd, b_hat, GAINS, *nominal(q, dq), function, epsilon)
        tau, S, hs_norm, phi = ref.ansftsmc(np.array(q), np.array(dq), np.array(qd), np.array(dqd),
                                            np.array(ddqd), np.array(b_hat), switching=name, epsilon=epsilon)
        np.testing.assert_allclose(law.tau, tau, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(law.S, S, rtol=1e-12, atol=1e-14)
        assert law.hs_norm == pytest.approx(hs_norm, rel=1e-12)
        np.testing.assert_allclose(law.phi, phi, rtol=1e-14)
        # the 2-joint hot path agrees with the n-joint functions of eqs. (11), (15)
        e1, e2 = [x - r for x, r in zip(q, qd)], [x - r for x, r in zip(dq, dqd)]
        np.testing.assert_allclose(law.S, sliding_surface(e1, e2, GAINS), rtol=1e-13, atol=1e-15)
        hs = [h * s for h, s in zip(surface_gain(e1, e2, GAINS), law.S)]
        assert law.hs_norm == pytest.approx(math.hypot(*hs), rel=1e-12)


def test_regressor_is_one_norm_q_and_squared_norm_dq():
    # docs/mathematics.md: the paper's printed [1, ||x1||, ||x1||] is a typo for [1, ||q||, ||q'||^2] (Assumption 1)
    assert regressor([3.0, 4.0], [1.0, 2.0]) == [1.0, 5.0, 5.0]


def test_sig_is_odd_finite_and_never_complex():
    for x in (-2.0, -1e-300, 0.0, 1e-300, 2.0):
        for p in (0.2, 0.6, 1.0, 1.4):
            value = sig(x, p)
            assert isinstance(value, float) and math.isfinite(value)
            assert sig(-x, p) == -value
    assert sig(-8.0, 1 / 3) == pytest.approx(-2.0)


def test_adaptive_update_is_the_exact_solution_of_eq_23():
    # b' = eta (c Phi - m b) with c, Phi held: compare with a fine explicit integration
    gains = Gains(eta=0.1, m=0.5)
    b, hs, phi, h = [0.1, 0.2, 0.3], 2.0, [1.0, 1.5, 4.0], 0.7
    exact = adaptive_gain_update(hs, phi, b, gains, h)
    x, n = list(b), 200000
    for _ in range(n):
        x = [xi + h / n * r for xi, r in zip(x, adaptive_gain_rate(hs, phi, x, gains))]
    np.testing.assert_allclose(exact, x, rtol=1e-5)
    # and it stays positive from a positive start (the rate is >= -eta m b)
    assert all(v > 0 for v in adaptive_gain_update(0.0, phi, b, gains, 100.0))


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_n_joint_law_matches_numpy_with_distinct_gains(n):
    # the n-joint form (robot controllers) against the matrix form, on a random SPD M0 and bias:
    # every gain distinct, so a gain used for another, or a dropped term, shows
    rng = np.random.default_rng(70 + n)
    for trial in range(60):
        q, dq, qd, dqd, ddqd = (rng.uniform(-2, 2, n) for _ in range(5))
        g = dict(k1=rng.uniform(0.5, 5), k2=rng.uniform(0.5, 5), a=rng.uniform(1.1, 2.5), lambda1=rng.uniform(0.5, 3),
                 lambda2=rng.uniform(3, 6), gamma=rng.uniform(0.1, 0.9), eta=0.1, m=0.001)
        b_hat, epsilon = rng.uniform(0.05, 2, 3), rng.uniform(0.05, 2)
        M, bias = ref.random_spd(rng, n), rng.uniform(-20, 20, n)
        for switching in (SIGN, TANH):
            law = control_torque(q.tolist(), dq.tolist(), qd.tolist(), dqd.tolist(), ddqd.tolist(), b_hat.tolist(),
                                 Gains(**g), M.tolist(), bias.tolist(), switching, epsilon)
            tau, S, hs_norm, phi = ref.ansftsmc_n(q, dq, qd, dqd, ddqd, b_hat, g, M, bias, switching, epsilon)
            np.testing.assert_allclose(law.tau, tau, rtol=1e-10, atol=1e-9)
            np.testing.assert_allclose(law.S, S, rtol=1e-12, atol=1e-14)
            assert law.hs_norm == pytest.approx(hs_norm, rel=1e-12)
            np.testing.assert_allclose(law.phi, phi, rtol=1e-14)


def test_two_joint_law_with_distinct_gains_matches_numpy():
    # the law on the two-link arm's nominal model with every gain distinct (the paper's lambda1 =
    # lambda2 would hide a swap)
    rng = np.random.default_rng(24)
    for q, dq, qd, dqd, ddqd, b_hat in random_states(200, 24):
        g = dict(k1=rng.uniform(0.5, 5), k2=rng.uniform(0.5, 5), a=rng.uniform(1.1, 2.5), lambda1=rng.uniform(0.5, 3),
                 lambda2=rng.uniform(3, 6), gamma=rng.uniform(0.1, 0.9), eta=0.1, m=0.001)
        for function, name, epsilon in ((SIGN, "sign", 1.0), (TANH, "tanh", rng.uniform(0.05, 2))):
            law = control_torque(q, dq, qd, dqd, ddqd, b_hat, Gains(**g), *nominal(q, dq), function, epsilon)
            tau, S, hs_norm, phi = ref.ansftsmc(*map(np.array, (q, dq, qd, dqd, ddqd, b_hat)), g, ref.NOMINAL,
                                                name, epsilon)
            np.testing.assert_allclose(law.tau, tau, rtol=1e-10, atol=1e-9)
            np.testing.assert_allclose(law.S, S, rtol=1e-12, atol=1e-14)
            assert law.hs_norm == pytest.approx(hs_norm, rel=1e-12)


def test_adaptive_rate_is_eq_23_and_update_integrates_it_for_every_component():
    # b' = eta (||hS|| Phi - m b), each component with its own Phi and b; the exact update over h
    # satisfies the ODE: its derivative in h (central difference) is the rate at the updated b
    gains = Gains(eta=0.3, m=0.2)
    hs, phi, b = 1.7, [1.0, 0.6, 2.5], [0.4, 1.3, 0.05]
    rate = adaptive_gain_rate(hs, phi, b, gains)
    assert rate == pytest.approx([0.3 * (1.7 * f - 0.2 * x) for f, x in zip(phi, b)], rel=1e-15)
    for h in (0.01, 0.5, 3.0):
        d = 1e-5
        up, down = adaptive_gain_update(hs, phi, b, gains, h + d), adaptive_gain_update(hs, phi, b, gains, h - d)
        derivative = [(u - w) / (2 * d) for u, w in zip(up, down)]
        np.testing.assert_allclose(derivative, adaptive_gain_rate(hs, phi, adaptive_gain_update(hs, phi, b, gains, h),
                                                                  gains), rtol=1e-7)
    assert adaptive_gain_update(hs, phi, b, gains, 0.0) == b
    # the equilibrium ||hS|| Phi / m is reached for h -> infinity
    np.testing.assert_allclose(adaptive_gain_update(hs, phi, b, gains, 1e4), [hs * f / 0.2 for f in phi], rtol=1e-12)


def test_regressor_and_b_hat_start_for_any_n():
    assert regressor([1.0, 2.0, 2.0], [3.0]) == [1.0, 3.0, 9.0]
    assert regressor([-3.0], [-1.0, 1.0, 1.0]) == [1.0, 3.0, 3.0]
    assert len(B_HAT_START) == 3 and all(b > 0 for b in B_HAT_START)   # must be > 0 (docs/mathematics.md section 2)


def test_sig_is_the_signed_power():
    for x in (-3.0, -1.0, -0.5, 0.25, 1.0, 2.0):
        for p in (0.3, 1.0, 1.7):
            assert sig(x, p) == pytest.approx(np.sign(x) * abs(x) ** p, rel=1e-15)
    assert sig(0.0, 0.5) == 0.0 and sig(-0.0, 2.0) == 0.0


def test_defaults_are_the_papers_and_the_documented_ones():
    # Section 4 of the paper (transcribed independently in reference_numpy.PAPER_GAINS); b_hat(0) is not
    # in the paper: docs/mathematics.md documents 0.1 each
    assert Gains()._asdict() == pytest.approx(ref.PAPER_GAINS, rel=1e-15)
    assert B_HAT_START == (0.1, 0.1, 0.1)


def test_switching_codes_are_the_fmus_enumeration_items():
    # a host sets the FMU's switching enumeration to the law's code: item k is SWITCHING_ITEMS[k - 1]
    from fmu_controller.ansftsmc.fmu import SWITCHING_ITEMS
    assert (SWITCHING_ITEMS[SIGN - 1][0], SWITCHING_ITEMS[TANH - 1][0]) == ("sign", "tanh")
    assert len(SWITCHING_ITEMS) == 2


def test_default_epsilon_is_eq_39():
    # tanh(S_i h_i / epsilon) with the default epsilon is eq. (39), epsilon = 1
    for q, dq, qd, dqd, ddqd, b_hat in random_states(50, 25):
        law = control_torque(q, dq, qd, dqd, ddqd, b_hat, GAINS, *nominal(q, dq), TANH)
        tau = ref.ansftsmc(*map(np.array, (q, dq, qd, dqd, ddqd, b_hat)), switching="tanh", epsilon=1.0)[0]
        np.testing.assert_allclose(law.tau, tau, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("function", [SIGN, TANH])
def test_n_joint_law_at_zero_error_and_at_z_zero(function):
    # e1 = e2 = 0: S = 0 and h S = 0, so sw = 0 (sgn 0 = 0): the torque is the nominal inverse dynamics
    rng = np.random.default_rng(26)
    n = 3
    M, bias = ref.random_spd(rng, n), rng.uniform(-5, 5, n)
    q, dq, ddq = (rng.uniform(-1, 1, n).tolist() for _ in range(3))
    b_hat = [0.7, 0.4, 0.9]
    law = control_torque(q, dq, q, dq, ddq, b_hat, GAINS, M.tolist(), bias.tolist(), function)
    assert law.S == [0.0] * n and law.hs_norm == 0.0
    np.testing.assert_allclose(law.tau, bias + M @ ddq, rtol=1e-13, atol=1e-13)
    # z = 0 on joint 1 with e1 != 0: h_1 = 0, so joint 1's switching term is 0 (numpy: sign(0) = 0)
    e1 = [0.2, 0.05, -0.1]
    q_z = [x + e for x, e in zip(q, e1)]
    dq_z = [dq[0] - GAINS.k1 * e1[0], dq[1] + 0.3, dq[2] - 0.2]
    law = control_torque(q_z, dq_z, q, dq, ddq, b_hat, GAINS, M.tolist(), bias.tolist(), function)
    tau = ref.ansftsmc_n(*map(np.array, (q_z, dq_z, q, dq, ddq, b_hat)), GAINS._asdict(), M, bias, function, 1.0)[0]
    np.testing.assert_allclose(law.tau, tau, rtol=1e-12, atol=1e-12)
