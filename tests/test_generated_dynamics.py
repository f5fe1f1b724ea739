"""The generated straight-line dynamics of a robot (fmu_plant/robot_arm/codegen.py, generated.py) against
pinocchio and against the generic algorithms it was traced from, on the shipped and the test robots."""
import numpy as np
import pytest

from fmu_plant.robot_arm import codegen, generated
from fmu_plant.robot_arm import rigid_body as rb
from fmu_plant.robot_arm.urdf import load_urdf
from test_rigid_body import ROBOTS, Pinocchio, relative_error, robot, states

# the generated code does the generic code's arithmetic less the folded operations; a few ulps per
# operation over some 2,000 of them
AGREEMENT = 1e-12


def compiled(model):
    namespace = {}
    exec(compile(codegen.generate(model, "a test robot"), "<generated>", "exec"), namespace)
    return namespace["STRUCTURE"], namespace["forward_dynamics"], namespace["mass_matrix_and_bias"]


@pytest.mark.parametrize("name", ROBOTS)
def test_generated_dynamics_match_pinocchio_and_the_generic_algorithms(name):
    text, model = robot(name)
    reference = Pinocchio(text, model)
    forward, both = generated.bind(model, compiled(model))
    rng = np.random.default_rng(7)
    for q, dq, _, tau in states(model, rng, count=20):
        q, dq, tau = list(q), list(dq), list(tau)
        ddq = forward(q, dq, tau)
        assert relative_error(ddq, reference.aba(q, dq, tau)) <= AGREEMENT
        assert relative_error(ddq, rb.forward_dynamics(model, q, dq, tau)) <= AGREEMENT
        matrix, bias = both(q, dq)
        assert relative_error(matrix, reference.mass_matrix(q)) <= AGREEMENT
        assert relative_error(bias, reference.nle(q, dq)) <= AGREEMENT
        assert all(matrix[i][j] == matrix[j][i] for i in range(model.n) for j in range(model.n))


def test_parameters_are_arguments_not_folded():
    _, model = robot("ur5")
    code = compiled(model)
    changed = rb.with_parameters(model, masses=[2.0, None, 9.0, None, 0.5, None], armature=[0.3] * 6,
                                 gravity=(1.0, -2.0, -9.0))
    forward, both = generated.bind(changed, code)          # the same code, the new parameters
    rng = np.random.default_rng(8)
    for q, dq, _, tau in states(changed, rng, count=10):
        q, dq, tau = list(q), list(dq), list(tau)
        assert relative_error(forward(q, dq, tau), rb.forward_dynamics(changed, q, dq, tau)) <= AGREEMENT
        matrix, bias = both(q, dq)
        reference_matrix, reference_bias = rb.mass_matrix_and_bias(changed, q, dq)
        assert relative_error(matrix, reference_matrix) <= AGREEMENT
        assert relative_error(bias, reference_bias) <= AGREEMENT


def test_code_of_another_structure_is_not_bound():
    _, ur5 = robot("ur5")
    _, spatial = robot("spatial")
    assert generated.bind(spatial, compiled(ur5)) is None
    data = ur5.to_dict()
    data["joints"][2]["origin"]["translation"][0] += 1e-3        # another geometry, the same joints
    assert generated.bind(rb.RobotModel(data), compiled(ur5)) is None


def test_a_singular_model_or_a_state_too_large_gets_the_generic_error():
    from test_rigid_body import GOOD
    massless = load_urdf(GOOD.replace("""    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/>
    </inertial>
""", ""))                                                  # link l2 has no inertial: j2 moves nothing
    forward, _ = generated.bind(massless, compiled(massless))
    with pytest.raises(ValueError, match="joint 'j2' has articulated inertia 0.0"):
        forward([0.2, 0.1], [0.0, 0.0], [0.0, 0.0])
    _, paper = robot("paper")
    with pytest.raises(OverflowError, match="articulated inertia nan"):
        generated.bind(paper, compiled(paper))[0]([float("nan"), 0.2], [0.0, 0.0], [0.0, 0.0])
    # a mass set to 0 zeroes that body's inertia: another structure, so the generic code is used
    assert generated.bind(rb.with_parameters(paper, masses=[1.0, 0.0]), compiled(paper)) is None


def test_the_generated_module_folds_the_frames():
    _, model = robot("ur5")
    text = codegen.generate(model, "ur5.urdf")
    assert text.startswith("# Dynamics of robot 'ur5' (6 joints), generated from ur5.urdf")
    code = [line for line in text.splitlines() if not line.lstrip().startswith("#")]
    assert not any(line.lstrip().startswith(("for ", "while ")) for line in code)   # no loops at run time
    assert "6.123233995736766e-17" not in text                                  # cos(pi/2) taken as 0
    assert "def forward_dynamics(q, dq, tau, p):" in text and "def mass_matrix_and_bias(q, dq, p):" in text
