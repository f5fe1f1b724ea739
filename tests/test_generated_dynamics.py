"""The generated straight-line dynamics of a robot (fmu_plant/robot_arm/codegen.py, generated.py) against
pinocchio and against the generic algorithms it was traced from, on the shipped and the test robots."""
import math

import numpy as np
import pytest

from fmu_plant.robot_arm import codegen, generated
from fmu_plant.robot_arm import aba, crba, frames
from fmu_plant.robot_arm.model import RobotModel, with_parameters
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
        assert relative_error(ddq, aba.forward_dynamics(model, q, dq, tau)) <= AGREEMENT
        matrix, bias = both(q, dq)
        assert relative_error(matrix, reference.mass_matrix(q)) <= AGREEMENT
        assert relative_error(bias, reference.nle(q, dq)) <= AGREEMENT
        assert all(matrix[i][j] == matrix[j][i] for i in range(model.n) for j in range(model.n))


@pytest.mark.parametrize("name", ["paper", "spatial", "ur5", "random-4-5", "random-7-8"])
def test_both_forward_dynamics_codegen_chooses_from_match_pinocchio(name):
    # codegen.generate emits whichever is shorter, the solve by M = L^T D L (so far always, n <= 8) or
    # the articulated body algorithm; both, compiled, give pinocchio's q'' and give up (None) on a
    # singular M or a non-finite state
    text, model = robot(name)
    reference = Pinocchio(text, model)
    p = generated.parameter_values(model)
    for builder in (codegen._forward_dynamics, codegen._forward_dynamics_by_solve):
        namespace = {}
        exec(compile(codegen.IMPORTS + codegen._function("forward_dynamics", "a test", model, builder)[0],
                     "<generated>", "exec"), namespace)
        forward = namespace["forward_dynamics"]
        for q, dq, _, tau in states(model, np.random.default_rng(14), count=10):
            q, dq, tau = list(q), list(dq), list(tau)
            ok, ddq = forward(q, dq, tau, p)
            assert ok and relative_error(ddq, reference.aba(q, dq, tau)) <= AGREEMENT
        assert forward([0.1] * model.n, [0.0] * model.n, [0.0] * model.n, (0.0,) * len(p))[0] is False   # D = 0
    chosen = codegen.generate(model, "a test")
    assert "M = L^T D L);" in chosen.split("def forward_dynamics")[1].split("\n")[1]
    assert codegen._size(model, codegen._forward_dynamics_by_solve) < codegen._size(model, codegen._forward_dynamics)


def assert_agrees_with_the_generic_algorithms(bound, model, seed, count):
    """The bound generated functions give the generic forward dynamics, M and bias of ``model``."""
    forward, both = bound
    for q, dq, _, tau in states(model, np.random.default_rng(seed), count=count):
        q, dq, tau = list(q), list(dq), list(tau)
        assert relative_error(forward(q, dq, tau), aba.forward_dynamics(model, q, dq, tau)) <= AGREEMENT
        matrix, bias = both(q, dq)
        reference_matrix, reference_bias = crba.mass_matrix_and_bias(model, q, dq)
        assert relative_error(matrix, reference_matrix) <= AGREEMENT
        assert relative_error(bias, reference_bias) <= AGREEMENT


def test_parameters_are_arguments_not_folded():
    _, model = robot("ur5")
    code = compiled(model)
    changed = with_parameters(model, masses=[2.0, None, 9.0, None, 0.5, None], armature=[0.3] * 6,
                                 gravity=(1.0, -2.0, -9.0))
    assert_agrees_with_the_generic_algorithms(generated.bind(changed, code), changed, 8, 10)   # the same code, new parameters


def test_code_of_another_structure_is_not_bound():
    _, ur5 = robot("ur5")
    _, spatial = robot("spatial")
    assert generated.bind(spatial, compiled(ur5)) is None
    data = ur5.to_dict()
    data["joints"][2]["origin"]["translation"][0] += 1e-3        # another geometry, the same joints
    assert generated.bind(RobotModel(data), compiled(ur5)) is None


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
    assert generated.bind(with_parameters(paper, masses=[1.0, 0.0]), compiled(paper)) is None


def test_the_generated_module_folds_the_frames():
    _, model = robot("ur5")
    text = codegen.generate(model, "ur5.urdf")
    assert text.startswith("# Dynamics of robot 'ur5' (6 joints), generated from ur5.urdf")
    code = [line for line in text.splitlines() if not line.lstrip().startswith("#")]
    assert not any(line.lstrip().startswith(("for ", "while ")) for line in code)   # no loops at run time
    assert "6.123233995736766e-17" not in text                                  # cos(pi/2) taken as 0
    assert "def forward_dynamics(q, dq, tau, p):" in text and "def mass_matrix_and_bias(q, dq, p):" in text


def evaluate(x, env):
    """The value of a traced expression (floats are constants), by the meaning of its kinds."""
    import math
    if isinstance(x, float):
        return x
    a = [evaluate(y, env) for y in x.args] if x.kind != "var" else None
    return {"var": lambda: env[x.args[0]], "neg": lambda: -a[0], "+": lambda: a[0] + a[1],
            "-": lambda: a[0] - a[1], "*": lambda: a[0] * a[1], "/": lambda: a[0] / a[1],
            "cos": lambda: math.cos(a[0]), "sin": lambda: math.sin(a[0])}[x.kind]()


def test_the_tracers_arithmetic_is_ieee_arithmetic_and_folds_the_constants():
    # every operation of the trace, on constants (floats and ints), variables and negated variables,
    # has the value Python's float arithmetic gives (IEEE 754: x * -1 == -x, a + -b == a - b exactly)
    trace = codegen._Trace()
    u, v = trace.variable("u"), trace.variable("v")
    env = {"u": 0.7, "v": -1.9}
    operands = [0.0, 1.0, -1.0, 2.0, -2.0, -3.5, 0, 1, 3, u, v, -u, -v, u * v, -(u * v)]
    ops = {codegen.add: lambda a, b: a + b, codegen.sub: lambda a, b: a - b,
           codegen.mul: lambda a, b: a * b, codegen.div: lambda a, b: a / b}
    for op, reference in ops.items():
        for a in operands:
            for b in operands:
                x, y = evaluate(codegen._value(a), env), evaluate(codegen._value(b), env)
                if op is codegen.div and y == 0.0:
                    continue
                result = op(a, b)
                assert isinstance(result, (float, codegen.Expr)), (op, a, b)
                assert evaluate(result, env) == reference(float(x), float(y)), (op.__name__, a, b)
    for a in operands:
        assert evaluate(codegen.neg(a) if not isinstance(a, codegen.Expr) else -a, env) == -evaluate(
            codegen._value(a), env)
        assert evaluate(codegen._Math.cos(codegen._value(a)), env) == math.cos(evaluate(codegen._value(a), env))
        assert evaluate(codegen._Math.sin(codegen._value(a)), env) == math.sin(evaluate(codegen._value(a), env))
    # the operators of an expression are these operations, with a constant on either side
    assert evaluate(2.0 + u, env) == 2.0 + 0.7 and evaluate(2.0 - u, env) == 2.0 - 0.7
    assert evaluate(2.0 * u, env) == 2.0 * 0.7 and evaluate(2.0 / u, env) == 2.0 / 0.7
    assert evaluate(u - 2.0, env) == 0.7 - 2.0 and evaluate(u / 2.0, env) == 0.7 / 2.0
    # folded (codegen's docstring: the robot's constants are folded): no operation for x + 0, x * 1, ...
    assert codegen.add(u, 0.0) is u and codegen.add(0.0, u) is u and codegen.sub(u, 0.0) is u
    assert codegen.mul(u, 1.0) is u and codegen.mul(1.0, u) is u and codegen.div(u, 1.0) is u
    assert codegen.mul(u, 0.0) == 0.0 and codegen.mul(0.0, u) == 0.0
    assert codegen.neg(codegen.neg(u)) is u and codegen.mul(-1.0, u) is codegen.neg(u)
    assert codegen.sub(0.0, u) is codegen.neg(u) and codegen.mul(-u, -v) is codegen.mul(u, v)
    # a negation is taken out of a product, so u * v and -u * v share the product
    assert codegen.mul(-u, v) is codegen.neg(codegen.mul(u, v)) and codegen.mul(u, -v) is codegen.neg(codegen.mul(u, v))
    # shared: a + b and b + a are one operation (they are the same float); a - b and b - a are not
    assert codegen.add(u, v) is codegen.add(v, u) and codegen.mul(u, v) is codegen.mul(v, u)
    assert codegen.sub(u, v) is not codegen.sub(v, u) and codegen.div(u, v) is not codegen.div(v, u)


def test_a_body_without_inertia_about_its_joint_axis_matches_pinocchio():
    # link l2 a thin rod along its joint j2's axis y: no inertia about that axis but ixx = izz > 0, a
    # physically valid inertia whose body still has rotational inertia (about j1's axis z, which
    # moves it): the generated code must keep that body's rotational terms
    from test_rigid_body import GOOD, L2_INERTIA
    text = GOOD.replace(L2_INERTIA, '<origin xyz="0.05 0 0"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0"'
                                    ' iyz="0" izz="0.002"/>')     # its centre of mass off j2's axis
    assert text != GOOD
    model = load_urdf(text)
    reference = Pinocchio(text, model)
    forward, both = generated.bind(model, compiled(model))
    rng = np.random.default_rng(9)
    for q, dq, _, tau in states(model, rng, count=10):
        q, dq, tau = list(q), list(dq), list(tau)
        assert relative_error(forward(q, dq, tau), reference.aba(q, dq, tau)) <= AGREEMENT
        matrix, bias = both(q, dq)
        assert relative_error(matrix, reference.mass_matrix(q)) <= AGREEMENT
        assert relative_error(bias, reference.nle(q, dq)) <= AGREEMENT


@pytest.mark.parametrize("name", ["ur5", "spatial", "random-5-6"])
def test_the_generated_code_computes_each_operation_once_and_names_only_what_is_reused(name):
    # straight-line code of the trace (codegen._function): an operation used once is computed where it
    # is used, one used more than once (or an output, or a checked articulated inertia) gets a name;
    # the trace shares equal operations, so no operation appears twice; the header counts the named ones
    import ast
    import re
    _, model = robot(name)
    text = codegen.generate(model, "a test robot")
    counts = [int(x) for x in re.search(r"\((\d+) operations for forward\n# dynamics, (\d+) for M", text).groups()]
    module = ast.parse(text)
    functions = {f.name: f for f in module.body if isinstance(f, ast.FunctionDef)}
    for function, count in zip(("forward_dynamics", "mass_matrix_and_bias"), counts):
        body = functions[function].body
        arguments = {t.id for s in body[1:] if isinstance(s, ast.Assign) and isinstance(s.value, ast.Name)
                     for t in (s.targets[0].elts if isinstance(s.targets[0], ast.Tuple) else s.targets)}
        # a pivot's check: ok = select(ok, t > bound, False); t = select(ok, t, 1.0)
        checks = [s for s in body if isinstance(s, ast.Assign) and (isinstance(s.value, ast.Constant) or (
            isinstance(s.value, ast.Call) and s.value.func.id == "select"))]
        named = [s for s in body if isinstance(s, ast.Assign) and isinstance(s.targets[0], ast.Name)
                 and not isinstance(s.value, ast.Name) and s.targets[0].id not in arguments and s not in checks]
        assert len(named) == count, function
        checked = {s.targets[0].id for s in checks} - {"ok"}
        loads = {}
        for node in ast.walk(functions[function]):
            if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load):
                loads[node.id] = loads.get(node.id, 0) + 1
        returned = {n.id for s in body if isinstance(s, ast.Return) for n in ast.walk(s) if isinstance(n, ast.Name)}
        for s in named:
            target = s.targets[0].id
            trig = isinstance(s.value, ast.Call)
            uses = loads.get(target, 0) - 2 * (target in checked)
            assert uses >= 2 or target in returned or target in checked or trig, (function, target, uses)
        operations = [ast.dump(n) for s in body if s not in checks for n in ast.walk(s)
                      if isinstance(n, (ast.BinOp, ast.UnaryOp, ast.Call))
                      and not (isinstance(n, ast.UnaryOp) and isinstance(n.operand, ast.Constant))]
        repeated = {d for d in operations if operations.count(d) > 1}
        assert not repeated, (function, sorted(repeated)[:3])


def _changed(data, change):
    import copy
    data = copy.deepcopy(data)
    change(data)
    return RobotModel(data)


def _set(path, value):
    def change(data):
        node = data
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value(node[path[-1]])
    return change


GEOMETRY_CHANGES = {   # what codegen folds in: each change alone, on the UR5
    "translation z": _set(("joints", 2, "origin", "translation", 2), lambda x: x + 1e-3),
    "translation x": _set(("joints", 2, "origin", "translation", 0), lambda x: x + 1e-3),
    "com x": _set(("joints", 3, "body", "com", 0), lambda x: x + 1e-3),
    "com z": _set(("joints", 3, "body", "com", 2), lambda x: x + 1e-3),
    "joint type": _set(("joints", 4, "type"), lambda x: "prismatic"),
    "parent": _set(("joints", 5, "parent"), lambda x: x - 1),
    "a zero inertia entry": _set(("joints", 1, "body", "inertia"),
                                 lambda m: [[m[0][0], 1e-4, m[0][2]], [1e-4, m[1][1], m[1][2]], [m[2][0], m[2][1], m[2][2]]]),
    "no inertia about the axis": _set(("joints", 3, "body", "inertia"),
                                      lambda m: [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.0]]),
    "a rod along x": _set(("joints", 3, "body", "inertia"),
                          lambda m: [[0.0, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]]),
    "a body without inertia about its com": _set(("joints", 5, "body", "inertia"),
                                                 lambda m: [[0.0] * 3 for _ in range(3)]),
}


@pytest.mark.parametrize("change", GEOMETRY_CHANGES)
def test_code_is_bound_only_to_a_model_it_computes_right(change):
    # generated.bind's structure check: code traced for one geometry must not be used for another;
    # if it is bound, it gives the generic algorithms' dynamics of the model it is bound to
    _, ur5 = robot("ur5")
    changed = _changed(ur5.to_dict(), GEOMETRY_CHANGES[change])
    bound = generated.bind(changed, compiled(ur5))
    if bound is not None:
        assert_agrees_with_the_generic_algorithms(bound, changed, 10, 3)
    # and the structure tells them apart (the check is not merely a comparison that always fails)
    assert generated.structure(changed) != generated.structure(ur5)


def test_snap_takes_entries_within_snap_of_0_and_1_as_exact():
    # codegen's docstring: frame entries within 1e-15 of 0 or +-1 are taken as exact (cos(pi/2))
    assert generated.SNAP == 1e-15
    assert generated.snap(math.cos(math.pi / 2)) == 0.0 and generated.snap(-math.cos(math.pi / 2)) == 0.0
    for exact in (0.0, 1.0, -1.0):
        assert generated.snap(exact + 1e-16) == exact and generated.snap(exact - 1e-16) == exact
        assert generated.snap(exact + 4e-15) == exact + 4e-15 and generated.snap(exact - 4e-15) == exact - 4e-15
    assert generated.snap(1e-15) == 0.0 and generated.snap(-1e-15) == 0.0     # within: the bound included
    assert generated.snap(0.5) == 0.5 and generated.snap(2.0) == 2.0 and generated.snap(-2.0) == -2.0


def test_any_traced_result_becomes_code_that_computes_it():
    # codegen._function on a trace whose results are a negation used twice (also as an output), a
    # product used once and an output listed twice: the code's values are those of the trace
    _, model = robot("paper")

    def builder(symbolic, trace):
        q, dq, tau = ([trace.variable(f"{v}{i}") for i in range(symbolic.n)] for v in ("q", "dq", "tau"))
        negated = -(q[0] * q[1])
        return ("q", "dq", "tau"), [negated, negated * tau[0] + dq[1], negated]

    text, _ = codegen._function("forward_dynamics", "a test", model, builder)
    namespace = {}
    exec(compile(codegen.IMPORTS + text, "<test>", "exec"), namespace)
    q, dq, tau = [0.3, -1.7], [0.2, 0.9], [2.5, -1.0]
    p = generated.parameter_values(model)
    assert namespace["forward_dynamics"](q, dq, tau, p) == (True, [-(0.3 * -1.7), -(0.3 * -1.7) * 2.5 + 0.9, -(0.3 * -1.7)])


def test_where_the_generated_code_gives_up_the_generic_algorithm_answers():
    # bind's contract: where the generated forward dynamics is not ok (its check of an articulated
    # inertia failed) or not finite, q'' is the generic forward dynamics', for the same q, q', tau
    _, model = robot("paper")
    structure, _, both = compiled(model)
    q, dq, tau = [0.3, -0.4], [1.5, -2.0], [4.0, 7.0]
    for answer in ((False, [1.0, 2.0]), (True, [1.0, math.inf]), (True, [math.nan, 0.0])):
        forward, _ = generated.bind(model, (structure, lambda q, dq, tau, p, answer=answer: answer, both))
        assert forward(q, dq, tau) == aba.forward_dynamics(model, q, dq, tau), answer
    forward, _ = generated.bind(model, (structure, lambda q, dq, tau, p: (True, [1.0, -2.0]), both))
    assert forward(q, dq, tau) == [1.0, -2.0]


@pytest.mark.parametrize("inertia", [[[0.0, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.02]],     # a rod along x
                                     [[0.02, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.0]]])    # a disc: none about z
def test_code_is_not_bound_to_a_model_with_another_zero_inertia_entry(inertia):
    # the paper arm's second body, once with a full diagonal inertia, once with one diagonal entry 0:
    # the code traced for one folds that entry (0) or takes it as a parameter; bound, it must be right
    _, paper = robot("paper")
    full = _changed(paper.to_dict(), _set(("joints", 1, "body", "inertia"),
                                          lambda m: [[0.01, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.02]]))
    other = _changed(paper.to_dict(), _set(("joints", 1, "body", "inertia"), lambda m: inertia))
    for code_for, model in ((full, other), (other, full)):
        bound = generated.bind(model, compiled(code_for))
        if bound is not None:
            q, dq, tau = [0.3, -0.4], [1.5, -2.0], [4.0, 7.0]
            assert relative_error(bound[0](q, dq, tau), aba.forward_dynamics(model, q, dq, tau)) <= AGREEMENT
            matrix, bias = bound[1](q, dq)
            reference_matrix, reference_bias = crba.mass_matrix_and_bias(model, q, dq)
            assert relative_error(matrix, reference_matrix) <= AGREEMENT
            assert relative_error(bias, reference_bias) <= AGREEMENT


@pytest.mark.parametrize("turn", [0.0, 0.7, -2.1])
def test_local_entries_are_the_entries_that_are_non_zero_for_generic_values(turn):
    # generated.local_entries: which of h = m c and J about the frame's origin (frames.body_inertia of the
    # body turned by frames.turned_body) can be non-zero, for each pattern of zero centre-of-mass and
    # inertia entries; with generic (random) values for the others they are non-zero exactly there
    rng = np.random.default_rng(17)
    for pattern in range(2 ** 9):
        nonzero = [bool(pattern >> k & 1) for k in range(9)]
        values = [float(rng.uniform(0.1, 1.0)) * rng.choice([-1.0, 1.0]) if used else 0.0 for used in nonzero]
        m = float(rng.uniform(0.5, 3.0))
        entry = (0,) * 14 + (m, *values)
        local = frames.body_inertia(m, *frames.turned_body(values, turn))
        actual = tuple(x != 0.0 for x in local[1:])
        assert generated.local_entries(entry, turn) == actual, (nonzero, turn)


@pytest.mark.parametrize("name", ["paper", "ur5", "random-5-6"])
def test_the_size_codegen_chooses_by_is_the_number_of_operations_in_the_code(name):
    # codegen._size (what generate compares to choose the shorter forward dynamics) counts the operations
    # the emitted code computes: its arithmetic and its cos and sin calls, each once (no operation repeats)
    import ast
    _, model = robot(name)
    for function, builder in (("forward_dynamics", codegen._forward_dynamics),
                              ("forward_dynamics", codegen._forward_dynamics_by_solve),
                              ("mass_matrix_and_bias", codegen._mass_matrix_and_bias)):
        tree = ast.parse(codegen._function(function, "a test", model, builder)[0])
        operations = [n for n in ast.walk(tree) if isinstance(n, ast.BinOp)
                      or (isinstance(n, ast.Call) and n.func.id != "select")   # a pivot's check, not an operation
                      or (isinstance(n, ast.UnaryOp) and isinstance(n.op, ast.USub)
                          and not isinstance(n.operand, ast.Constant))]
        assert codegen._size(model, builder) == len(operations), builder.__name__
