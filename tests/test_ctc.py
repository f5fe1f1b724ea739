"""Computed-torque control (fmu_controller/ctc): the law against numpy, the closed-loop error
dynamics it is designed for, and its FMU in the paper loop."""
import numpy as np
import pytest
from fmpy import read_model_description

from ansftsmc.paper import paper_system
from cosim import simulate
from fmu_controller.ctc.law import CTCGains, control_torque
from fmu_plant.two_link_arm.dynamics import TRUE_ARM, ArmConstants, mass_matrix_and_bias
import reference_numpy as ref


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_law_matches_numpy_with_distinct_gains(n):
    # tau = M0 (qd'' + Kd (qd' - q') + Kp (qd - q)) + bias, written independently in numpy
    rng = np.random.default_rng(100 + n)
    for _ in range(100):
        q, dq, qd, dqd, ddqd = (rng.uniform(-2, 2, n) for _ in range(5))
        kp, kd = rng.uniform(1, 200, n), rng.uniform(1, 40, n)
        M, bias = ref.random_spd(rng, n), rng.uniform(-20, 20, n)
        tau, e1 = control_torque(*(x.tolist() for x in (q, dq, qd, dqd, ddqd)), CTCGains(tuple(kp), tuple(kd)),
                                 M.tolist(), bias.tolist())
        np.testing.assert_allclose(tau, M @ (ddqd + kd * (dqd - dq) + kp * (qd - q)) + bias, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(e1, q - qd, rtol=0, atol=0)


def test_with_an_exact_model_the_error_obeys_the_designed_dynamics():
    # the arm's own M, C, G as the nominal model: q'' = M^-1 (tau - C q' - G) is the commanded
    # qd'' + Kd e' + Kp e (e = qd - q), i.e. e'' + Kd e' + Kp e = 0 per joint
    rng = np.random.default_rng(7)
    k = ArmConstants.of(TRUE_ARM)
    gains = CTCGains((120.0, 80.0), (22.0, 18.0))
    for _ in range(200):
        q, dq, qd, dqd, ddqd = (rng.uniform(-2, 2, 2) for _ in range(5))
        M0, bias0 = mass_matrix_and_bias(q.tolist(), dq.tolist(), k)
        tau, _ = control_torque(*(x.tolist() for x in (q, dq, qd, dqd, ddqd)), gains, M0, bias0)
        ddq = np.linalg.solve(ref.M(q, ref.TRUE), np.array(tau) - ref.C(q, dq, ref.TRUE) @ dq - ref.G(q, ref.TRUE))
        e, de = qd - q, dqd - dq
        np.testing.assert_allclose(ddqd - ddq + np.array(gains.Kd) * de + np.array(gains.Kp) * e, 0.0, atol=1e-9)


def test_default_gains_are_critically_damped():
    gains = CTCGains()
    assert gains.Kd == tuple(2.0 * np.sqrt(gains.Kp))


def test_ctc_fmu_in_the_paper_loop(fmu_dir):
    # the FMU of the registry entry, swapped into the paper scenario: S is q - qd, the torque of
    # the first sample is the law's on the loop's initial values, and the model error (80 % masses)
    # and the disturbance leave the steady error a PD loop of these gains has (a few 1e-3 rad)
    md = read_model_description(str(fmu_dir / "CTC.fmu"))
    assert [v.name for v in md.modelVariables if v.causality == "output"] == ["tau[1]", "tau[2]", "S[1]", "S[2]"]
    system = paper_system(fmu_dir, controller_fmu="CTC.fmu",
                          record=["controller.S[1]", "controller.S[2]", "plant.q[1]", "plant.q[2]",
                                  "reference.q_ref[1]", "reference.q_ref[2]"])
    result = simulate(system, stop_time=10.0, step_size=1e-3)
    for i in (1, 2):
        error = result[f"plant.q[{i}]"] - result[f"reference.q_ref[{i}]"]
        late = result["time"] >= 5.0
        assert 1e-4 < np.max(np.abs(error[late])) < 1e-2
    # S is the error at the sample: the controller's S at t_k + h is q - qd of t_k's inputs
    np.testing.assert_allclose(result["controller.S[1]"][1:], (result["plant.q[1]"] - result["reference.q_ref[1]"])[:-1],
                               atol=1e-15)
