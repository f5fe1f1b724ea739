"""The comparison controllers: laws against numpy, the shared interface, and their parameter errors."""
import inspect
import random

import numpy as np
import pytest
from fmpy import read_model_description

from fmu_controller.nsftsmc import law as nsftsmc
from fmu_controller.nstsmc import law as nstsmc
from fmu_plant.two_link_arm.dynamics import ArmConstants, NOMINAL_ARM, mass_matrix_and_bias
from fmi_helpers import ERROR, OK, Instance
import reference_numpy as ref

NOMINAL = ArmConstants.of(NOMINAL_ARM)


def nominal(q, dq):
    """M0(q) and C0 q' + G0 of the two-link arm's nominal model, as the controller FMUs give the laws."""
    return mass_matrix_and_bias(list(q), list(dq), NOMINAL)


def states(n, seed):
    rng = random.Random(seed)
    for _ in range(n):
        yield [np.array([rng.uniform(-3, 3), rng.uniform(-3, 3)]) for _ in range(2)] + \
              [np.array([rng.uniform(-3, 3), rng.uniform(-3, 3)]) for _ in range(3)]


@pytest.mark.parametrize("form", [nstsmc.FENG, nstsmc.PRINTED])
def test_nstsmc_matches_numpy(form):
    for q, dq, qd, dqd, ddqd in states(500, 41):
        tau, s = nstsmc.control_torque(list(q), list(dq), list(qd), list(dqd), list(ddqd), nstsmc.NSTSMCGains(),
                                       *nominal(q, dq), form)
        tau_ref, s_ref = ref.nstsmc(q, dq, qd, dqd, ddqd, printed=form == nstsmc.PRINTED)
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(s, s_ref, rtol=1e-12, atol=1e-14)


def test_nstsmc_switching_term_is_guarded_at_e2_zero():
    q, qd = [1.0, 0.5], [0.8, 0.7]
    tau, _ = nstsmc.control_torque(q, [0.3, -0.2], qd, [0.3, -0.2], [0.0, 0.0], nstsmc.NSTSMCGains(),
                                   *nominal(q, [0.3, -0.2]))
    expected = ref.C(np.array(q), np.array([0.3, -0.2]), ref.NOMINAL) @ [0.3, -0.2] + ref.G(np.array(q), ref.NOMINAL)
    np.testing.assert_allclose(tau, expected, rtol=1e-12)  # u0 = u1 = 0 when e2 = 0


@pytest.mark.parametrize("delta", [0.01, 0.0])
def test_nsftsmc_matches_numpy(delta):
    gains = nsftsmc.NSFTSMCGains(delta=delta)
    for q, dq, qd, dqd, ddqd in states(500, 43):
        tau, S = nsftsmc.control_torque(list(q), list(dq), list(qd), list(dqd), list(ddqd), gains, *nominal(q, dq))
        tau_ref, S_ref = ref.nsftsmc(q, dq, qd, dqd, ddqd, delta=delta)
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(S, S_ref, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_n_joint_baselines_match_numpy(n):
    # the n-joint forms (robot controllers) against the matrix forms on a random SPD M0 and bias, every
    # gain distinct per joint (a gain of one joint used for another, or two gains swapped, shows)
    rng = np.random.default_rng(90 + n)
    for _ in range(60):
        q, dq, qd, dqd, ddqd = (rng.uniform(-2, 2, n) for _ in range(5))
        M, bias = ref.random_spd(rng, n), rng.uniform(-20, 20, n)
        args = [x.tolist() for x in (q, dq, qd, dqd, ddqd)]
        c1, mu1, b = rng.uniform(0.5, 4, n), rng.uniform(2, 4), rng.uniform(0.1, 2, 3)
        mu2, regularization = mu1 * rng.uniform(1.1, 1.9), rng.uniform(1e-9, 1e-3)
        gains = nstsmc.NSTSMCGains(tuple(c1), mu1, mu2, *b, regularization)
        for form in (nstsmc.FENG, nstsmc.PRINTED):
            tau, s = nstsmc.control_torque(*args, gains, M.tolist(), bias.tolist(), form)
            tau_ref, s_ref = ref.nstsmc_n(q, dq, qd, dqd, ddqd, c1, mu1, mu2, b, M, bias, form == nstsmc.PRINTED,
                                          regularization)
            np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(s, s_ref, rtol=1e-12, atol=1e-14)
        g1, g2, b = rng.uniform(1, 3, n), rng.uniform(1.1, 1.9, n), rng.uniform(0.1, 2, 3)
        z1, z2 = rng.uniform(0.1, 2), rng.uniform(2, 4)
        for delta in (rng.uniform(0.001, 0.1), 0.0):
            gains = nsftsmc.NSFTSMCGains(tuple(g1), tuple(g2), z1, z2, delta, *b)
            tau, S = nsftsmc.control_torque(*args, gains, M.tolist(), bias.tolist())
            tau_ref, S_ref = ref.nsftsmc_n(q, dq, qd, dqd, ddqd, g1, g2, z1, z2, delta, b, M, bias)
            np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(S, S_ref, rtol=1e-12, atol=1e-14)


def test_two_joint_baselines_match_numpy_with_distinct_gains():
    # the laws on the two-link arm's nominal model with per-joint gains that differ (the defaults are
    # equal on both joints)
    rng = np.random.default_rng(44)
    for q, dq, qd, dqd, ddqd in states(300, 45):
        args = [list(x) for x in (q, dq, qd, dqd, ddqd)]
        c1, mu1, b = rng.uniform(0.5, 4, 2), rng.uniform(2, 4), rng.uniform(0.1, 2, 3)
        mu2, regularization = mu1 * rng.uniform(1.1, 1.9), rng.uniform(1e-9, 1e-3)
        gains = nstsmc.NSTSMCGains(tuple(c1), mu1, mu2, *b, regularization)
        for form in (nstsmc.FENG, nstsmc.PRINTED):
            tau, s = nstsmc.control_torque(*args, gains, *nominal(q, dq), form)
            tau_ref, s_ref = ref.nstsmc(q, dq, qd, dqd, ddqd, c1, mu1, mu2, b, printed=form == nstsmc.PRINTED,
                                        regularization=regularization)
            np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(s, s_ref, rtol=1e-12, atol=1e-14)
        g1, g2, b = rng.uniform(1, 3, 2), rng.uniform(1.1, 1.9, 2), rng.uniform(0.1, 2, 3)
        z1, z2, delta = rng.uniform(0.1, 2), rng.uniform(2, 4), rng.uniform(0.001, 0.1)
        tau, S = nsftsmc.control_torque(*args, nsftsmc.NSFTSMCGains(tuple(g1), tuple(g2), z1, z2, delta, *b),
                                        *nominal(q, dq))
        tau_ref, S_ref = ref.nsftsmc(q, dq, qd, dqd, ddqd, g1, g2, z1, z2, delta, b)
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(S, S_ref, rtol=1e-12, atol=1e-14)


def test_nsftsmc_unit_vector_term_at_norm_zero_and_one():
    # S / (||S|| + delta) is 0 at S = 0, also with delta = 0 (Fig. 18), and is the plain formula at
    # ||S|| = 1: with Gamma1 = 1 and e2 = 0, e1 = (0.5, 0) gives S = e1 + e1 = (1, 0) exactly
    q, dq, ddq = np.array([0.9, -0.4]), np.array([0.3, 0.2]), np.array([0.5, -1.0])
    for delta in (0.0, 0.01):
        gains = nsftsmc.NSFTSMCGains(Gamma1=(1.0, 1.0), delta=delta)
        M = ref.M(q, ref.NOMINAL)
        bias = ref.C(q, dq, ref.NOMINAL) @ dq + ref.G(q, ref.NOMINAL)
        for qd in (q, q - [0.5, 0.0]):
            expected, S_ref = ref.nsftsmc(q, dq, qd, dq, ddq, (1.0, 1.0), delta=delta)
            assert np.linalg.norm(S_ref) in (0.0, 1.0)
            tau, S = nsftsmc.control_torque(list(q), list(dq), list(qd), list(dq), list(ddq), gains, M.tolist(),
                                            bias.tolist())
            np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-12)


def test_defaults_are_the_papers_comparisons():
    # reference_numpy transcribes Comparisons A and B (and delta = 0.01 of docs/mathematics.md section 4) independently
    def defaults(function):
        return {k: v.default for k, v in inspect.signature(function).parameters.items()
                if v.default is not inspect.Parameter.empty}
    a, b = defaults(ref.nstsmc), defaults(ref.nsftsmc)
    assert nstsmc.NSTSMCGains() == nstsmc.NSTSMCGains(a["C1"], a["mu1"], a["mu2"], *a["b"], a["regularization"])
    assert nsftsmc.NSFTSMCGains() == nsftsmc.NSFTSMCGains(b["Gamma1"], b["Gamma2"], b["z1"], b["z2"], b["delta"],
                                                          *b["b"])


def test_switching_term_codes_are_the_fmus_enumeration_items():
    # a host sets the NSTSMC FMU's switching_term enumeration to the law's code: item k is FORM_ITEMS[k - 1]
    from fmu_controller.nstsmc.fmu import FORM_ITEMS
    assert (FORM_ITEMS[nstsmc.FENG - 1][0], FORM_ITEMS[nstsmc.PRINTED - 1][0]) == ("feng", "printed")
    assert len(FORM_ITEMS) == 2


@pytest.mark.parametrize("model", ["NSTSMC", "NSFTSMC"])
def test_same_interface_as_ansftsmc(fmu_dir, model):
    def interface(name):
        md = read_model_description(str(fmu_dir / f"{name}.fmu"))
        return {(v.name, v.causality, v.unit) for v in md.modelVariables if v.causality in ("input", "output")}
    ansftsmc = {v for v in interface("ANSFTSMC") if not v[0].startswith("b_hat")}
    assert interface(model) == ansftsmc


@pytest.mark.parametrize("model, values, expected", [
    ("NSTSMC", {"mu2": 7.0}, "parameters mu2/mu1 = 7.0/3.0 = 2.3333333333333335 are out of range;"
                             " the exponent mu2/mu1 must lie in (1, 2)"),
    ("NSTSMC", {"C1[2]": 0.0}, "parameter C1[2] = 0.0 is out of range; it must lie in (0.0, inf)"),
    ("NSTSMC", {"b1": -0.5}, "parameter b1 = -0.5 is out of range; it must lie in [0.0, inf)"),
    ("NSFTSMC", {"Gamma2[1]": 2.0}, "parameter Gamma2[1] = 2.0 is out of range; it must lie in (1.0, 2.0)"),
    ("NSFTSMC", {"Gamma1[2]": 0.5}, "parameter Gamma1[2] = 0.5 is out of range; it must lie in [1.0, inf)"),
    ("NSFTSMC", {"delta": -0.01}, "parameter delta = -0.01 is out of range; it must lie in [0.0, inf)"),
    ("NSFTSMC", {"m1": 0.0}, "parameter m1 = 0.0 is out of range; it must lie in (0.0, inf)"),
])
def test_bad_parameters(fmu_dir, model, values, expected):
    instance = Instance(fmu_dir / f"{model}.fmu")
    assert instance.initialize(values) == ERROR
    assert instance.errors() == [expected]
    instance.free()


def test_delta_zero_runs(fmu_dir):
    instance = Instance(fmu_dir / "NSFTSMC.fmu")
    assert instance.initialize({"delta": 0.0}) == OK
    assert instance.do_step(0.0, 1e-3) == OK
    instance.free()


def test_nstsmc_exponent_check_with_small_and_zero_mu1(fmu_dir):
    # r = mu2 / mu1 is what must lie in (1, 2), whatever the size of mu1; mu1 = 0 is an out-of-range
    # parameter, reported as such (and r as undefined), not a division by zero
    instance = Instance(fmu_dir / "NSTSMC.fmu")
    assert instance.initialize({"mu1": 0.6, "mu2": 1.0}) == OK, instance.errors()
    instance.free()
    instance = Instance(fmu_dir / "NSTSMC.fmu")
    assert instance.initialize({"mu1": 0.0}) == ERROR
    assert instance.errors() == ["parameter mu1 = 0.0 is out of range; it must lie in (0.0, inf)",
                                 "parameters mu2/mu1 = 5.0/0.0 = nan are out of range; the exponent mu2/mu1 must"
                                 " lie in (1, 2)"]
    instance.free()
    for mu2 in (3.0, 6.0):   # r = 1 and r = 2: the interval is open at both ends
        instance = Instance(fmu_dir / "NSTSMC.fmu")
        assert instance.initialize({"mu1": 3.0, "mu2": mu2}) == ERROR
        assert instance.errors() == [f"parameters mu2/mu1 = {mu2!r}/3.0 = {mu2 / 3.0!r} are out of range; the exponent"
                                     " mu2/mu1 must lie in (1, 2)"]
        instance.free()
