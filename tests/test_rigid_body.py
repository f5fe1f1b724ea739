"""The robot model, its kinematics and algorithms (fmu_plant.robot_arm: model, frames, kinematics, crba, rnea, aba,
ltdl, friction), the URDF loader (fmu_plant.robot_arm.urdf) and fmu_common.linalg.

References: pinocchio (``pin`` on PyPI) for M (crba), C q' + G (nonLinearEffects and
rnea with zero acceleration), inverse dynamics (rnea) and forward dynamics (aba), on
the paper's arm, a spatial branching arm, the UR5 and random trees; eq. (40) of the
paper (fmu_plant.two_link_arm.dynamics) for the two-link arm; numpy for the linear algebra.
Joints are matched to pinocchio's by name, never by position.
"""
import ast
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fmu_common import linalg
from fmu_plant.robot_arm import aba, crba, frames, kinematics, ltdl, rnea
from fmu_plant.robot_arm.friction import friction_torque
from fmu_plant.robot_arm.model import DEFAULT_GRAVITY, RobotModel, base_subtree_roots, with_parameters
from fmu_plant.two_link_arm.dynamics import (NOMINAL_ARM, TRUE_ARM, ArmConstants, bias_torque, inertia_matrix,
                                             joint_acceleration)
from fmu_plant.robot_arm.urdf import URDFError, URDFWarning, load_urdf, robot_identifier, rpy_matrix

import pinocchio as pin      # the independent reference (the test extra installs it): never skipped


ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "ansftsmc" / "robots" / "paper_two_link.urdf"
UR5 = ROOT / "ansftsmc" / "robots" / "ur5.urdf"
SPATIAL = ROOT / "tests" / "robots" / "spatial_branch.urdf"
PAPER_GRAVITY = (0.0, -9.8, 0.0)
TOLERANCE = 1e-12          # relative: norm of the difference / norm of the reference (measured <= 3.3e-14)
STATES = 50


def relative_error(value, reference):
    reference = np.asarray(reference, dtype=float)
    return np.linalg.norm(np.asarray(value, dtype=float) - reference) / np.linalg.norm(reference)


class Pinocchio:
    """A pinocchio model of the same URDF, with our joint order mapped onto its by joint name."""

    def __init__(self, urdf_text, model):
        self.model = pin.buildModelFromXML(urdf_text)
        self.data = self.model.createData()
        self.model.gravity.linear = np.array(model.gravity)
        self.joints = [self.model.joints[self.model.getJointId(name)] for name in model.joint_names]
        assert all(self.model.existJointName(name) for name in model.joint_names)
        assert self.model.nv == model.n
        self.perm = [j.idx_v for j in self.joints]
        armature = np.zeros(self.model.nv)
        armature[self.perm] = model.armature
        self.model.armature = armature

    def q(self, q):
        out = np.zeros(self.model.nq)
        for joint, value in zip(self.joints, q):
            if joint.nq == 2:                     # continuous joints: (cos q, sin q) in pinocchio
                out[joint.idx_q:joint.idx_q + 2] = (math.cos(value), math.sin(value))
            else:
                out[joint.idx_q] = value
        return out

    def v(self, v):
        out = np.zeros(self.model.nv)
        out[self.perm] = v
        return out

    def mass_matrix(self, q):
        m = pin.crba(self.model, self.data, self.q(q))
        m = np.triu(m) + np.triu(m, 1).T
        return m[np.ix_(self.perm, self.perm)]

    def nle(self, q, dq):
        return pin.nonLinearEffects(self.model, self.data, self.q(q), self.v(dq))[self.perm]

    def rnea(self, q, dq, ddq):
        return pin.rnea(self.model, self.data, self.q(q), self.v(dq), self.v(ddq))[self.perm]

    def aba(self, q, dq, tau):
        return pin.aba(self.model, self.data, self.q(q), self.v(dq), self.v(tau))[self.perm]


def states(model, rng, count=STATES):
    for _ in range(count):
        yield (rng.uniform(-math.pi, math.pi, model.n), rng.uniform(-3, 3, model.n),
               rng.uniform(-5, 5, model.n), rng.uniform(-20, 20, model.n))


# --------------------------------------------------------------------------------------------
# Robots

def random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def fmt(values):
    return " ".join(repr(float(x)) for x in values)


def random_inertial(rng, pad="    "):
    """A random <inertial>: triangle-inequality principal moments, rotated by a random rotation."""
    a, b = rng.uniform(0.005, 0.08, 2)
    c = rng.uniform(abs(a - b), a + b)
    r = random_rotation(rng)
    tensor = r @ np.diag([a, b, c]) @ r.T
    return (f"{pad}<inertial>\n{pad}  <origin xyz=\"{fmt(rng.uniform(-0.2, 0.2, 3))}\""
            f" rpy=\"{fmt(rng.uniform(-math.pi, math.pi, 3))}\"/>\n"
            f"{pad}  <mass value=\"{float(rng.uniform(0.2, 3.0))!r}\"/>\n"
            f"{pad}  <inertia ixx=\"{float(tensor[0, 0])!r}\" ixy=\"{float(tensor[0, 1])!r}\""
            f" ixz=\"{float(tensor[0, 2])!r}\" iyy=\"{float(tensor[1, 1])!r}\" iyz=\"{float(tensor[1, 2])!r}\""
            f" izz=\"{float(tensor[2, 2])!r}\"/>\n{pad}</inertial>\n")


def random_tree_urdf(seed, moving):
    """A random tree: ``moving`` joints of random types and axes, fixed links in between, branches."""
    rng = np.random.default_rng(seed)
    links, parts, count, k = ["root"], [], 0, 0
    parts.append("  <link name=\"root\"/>\n")
    while count < moving:
        parent = links[-1] if rng.random() < 0.6 else links[rng.integers(len(links))]
        jtype = "fixed" if rng.random() < 0.3 else str(rng.choice(["revolute", "continuous", "prismatic"],
                                                                 p=[0.5, 0.25, 0.25]))
        child = f"link{k}"
        k += 1
        axis = random_unit(rng) if rng.random() < 0.5 else np.eye(3)[rng.integers(3)] * rng.choice([-1, 1])
        joint = (f"  <joint name=\"j{k}\" type=\"{jtype}\">\n    <parent link=\"{parent}\"/>\n"
                 f"    <child link=\"{child}\"/>\n    <origin xyz=\"{fmt(rng.uniform(-0.4, 0.4, 3))}\""
                 f" rpy=\"{fmt(rng.uniform(-math.pi, math.pi, 3))}\"/>\n")
        if jtype != "fixed":
            joint += f"    <axis xyz=\"{fmt(axis)}\"/>\n"
            if jtype != "continuous":
                joint += "    <limit lower=\"-3\" upper=\"3\" effort=\"100\" velocity=\"5\"/>\n"
            count += 1
        parts.append(joint + "  </joint>\n")
        inertial = "" if (jtype == "fixed" and rng.random() < 0.4) else random_inertial(rng)
        parts.append(f"  <link name=\"{child}\">\n{inertial}  </link>\n")
        links.append(child)
    body = "".join(parts[i] for i in rng.permutation(len(parts)))    # any document order
    return f"<?xml version=\"1.0\"?>\n<robot name=\"random_{seed}\">\n{body}</robot>\n"


def robot(name):
    """(urdf text, model with a non-zero armature) for a named test robot."""
    if name.startswith("random"):
        _, seed, moving = name.split("-")
        text = random_tree_urdf(int(seed), int(moving))
        model = load_urdf(text)
    else:
        path = {"paper": PAPER, "spatial": SPATIAL, "ur5": UR5}[name]
        text = path.read_text()
        model = load_urdf(path, gravity=PAPER_GRAVITY if name == "paper" else None)
    armature = [0.05 + 0.1 * k for k in range(model.n)]      # non-zero: a dropped armature shows
    return text, with_parameters(model, armature=armature)


ROBOTS = ["paper", "spatial", "ur5"] + [f"random-{seed}-{1 + seed % 8}" for seed in range(12)]


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_matches_pinocchio_crba(name):
    text, model = robot(name)
    ref = Pinocchio(text, model)
    rng = np.random.default_rng(1)
    for q, _, _, _ in states(model, rng):
        m = crba.mass_matrix(model, q)
        assert relative_error(m, ref.mass_matrix(q)) <= TOLERANCE
        assert all(m[i][j] == m[j][i] for i in range(model.n) for j in range(model.n))


@pytest.mark.parametrize("name", ROBOTS)
def test_bias_forces_match_pinocchio(name):
    text, model = robot(name)
    ref = Pinocchio(text, model)
    rng = np.random.default_rng(2)
    for q, dq, _, _ in states(model, rng):
        b = rnea.bias_forces(model, q, dq)
        assert relative_error(b, ref.nle(q, dq)) <= TOLERANCE
        assert relative_error(b, ref.rnea(q, dq, np.zeros(model.n))) <= TOLERANCE


@pytest.mark.parametrize("name", ROBOTS)
def test_inverse_dynamics_matches_pinocchio_rnea(name):
    text, model = robot(name)
    ref = Pinocchio(text, model)
    rng = np.random.default_rng(3)
    for q, dq, ddq, _ in states(model, rng):
        assert relative_error(rnea.inverse_dynamics(model, q, dq, ddq), ref.rnea(q, dq, ddq)) <= TOLERANCE


@pytest.mark.parametrize("name", ROBOTS)
def test_forward_dynamics_matches_pinocchio_aba(name):
    text, model = robot(name)
    ref = Pinocchio(text, model)
    rng = np.random.default_rng(4)
    for q, dq, _, tau in states(model, rng):
        assert relative_error(aba.forward_dynamics(model, q, dq, tau), ref.aba(q, dq, tau)) <= TOLERANCE


@pytest.mark.parametrize("name", ["spatial", "ur5", "random-5-6"])
def test_algorithms_agree_with_each_other(name):
    """Without pinocchio: ID = M ddq + b, FD inverts ID, and the combined call equals the separate ones."""
    _, model = robot(name)
    rng = np.random.default_rng(5)
    for q, dq, ddq, _ in states(model, rng, 20):
        m, b = crba.mass_matrix_and_bias(model, q, dq)
        assert m == crba.mass_matrix(model, q) and b == rnea.bias_forces(model, q, dq)
        tau = rnea.inverse_dynamics(model, q, dq, ddq)
        assert relative_error(tau, np.array(m) @ ddq + b) <= TOLERANCE
        assert relative_error(aba.forward_dynamics(model, q, dq, tau), ddq) <= TOLERANCE
        assert min(np.linalg.eigvalsh(m)) > 0


def in_coordinates(model, coordinates):
    """(the model, its kinematics function) for the algorithms in ``coordinates``: the base frame, the
    bodies' own frames, or those with each joint frame's rotation as one 3 x 3 matrix (the steps where
    it is not decomposed)."""
    import copy
    if coordinates == "base frame":
        return model, kinematics.base_frame_kinematics
    if coordinates == "body frames, E as 3 x 3":
        model = copy.copy(model)
        model.joint_frame_angles = (None,) * model.n
    return model, kinematics.body_frame_kinematics


COORDINATES = ["base frame", "body frames", "body frames, E as 3 x 3"]


@pytest.mark.parametrize("coordinates", COORDINATES)
@pytest.mark.parametrize("name", ROBOTS)
def test_each_algorithm_in_each_coordinates_matches_pinocchio(name, coordinates):
    """The composite rigid body algorithm, recursive Newton-Euler (q'' = 0 and not), the articulated body
    algorithm and the L^T D L solve, on the kinematics of the base frame (the runtime's) and of the
    bodies' own frames (what codegen traces), against pinocchio's crba, nonLinearEffects, rnea and aba;
    the solve's pivots are the articulated body algorithm's (the joints' articulated inertias)."""
    text, base = robot(name)
    ref = Pinocchio(text, base)
    model, kinematics_of = in_coordinates(base, coordinates)
    rng = np.random.default_rng(11)
    for q, dq, ddq, tau in states(model, rng, 20):
        q, dq, ddq, tau = list(q), list(dq), list(ddq), list(tau)
        at_q = kinematics_of(model, q)
        matrix = crba.composite_rigid_body_algorithm(model, at_q)
        assert relative_error(matrix, ref.mass_matrix(q)) <= TOLERANCE
        assert all(matrix[i][j] == matrix[j][i] for i in range(model.n) for j in range(model.n))
        assert relative_error(rnea.recursive_newton_euler(model, at_q, dq), ref.nle(q, dq)) <= TOLERANCE
        forces = rnea.recursive_newton_euler(model, at_q, dq, ddq)
        assert relative_error([f + a * x for f, a, x in zip(forces, model.armature, ddq)],
                              ref.rnea(q, dq, ddq)) <= TOLERANCE
        assert relative_error(aba.articulated_body_algorithm(model, at_q, dq, tau), ref.aba(q, dq, tau)) <= TOLERANCE
        assert relative_error(ltdl.ltdl_forward_dynamics(model, at_q, dq, tau), ref.aba(q, dq, tau)) <= TOLERANCE
        bias_acc, art, art_bias = aba.bias_terms(model, at_q, dq)
        _, pivots, _ = aba.articulated_inertias(model, at_q, bias_acc, art, art_bias, tau)
        ltdl.ltdl_solve(model, matrix, tau)
        assert relative_error([matrix[i][i] for i in range(model.n)], pivots) <= TOLERANCE
    massless = with_parameters(model, masses=[0.0] * model.n, armature=[0.0] * model.n)
    for forward in (aba.articulated_body_algorithm, ltdl.ltdl_forward_dynamics):
        with pytest.raises(ValueError, match="has articulated inertia 0.0"):
            forward(massless, kinematics_of(massless, [0.1] * model.n), [0.0] * model.n, [0.0] * model.n)


def random_steps(rng, prismatic, decomposed):
    """One joint's steps at a random q (kinematics.joint_steps) from a random joint frame, with the
    rotation of its frame decomposed into plane rotations or as one 3 x 3 matrix."""
    from types import SimpleNamespace
    exact = [np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]),      # quarter turns: Rz(pi/2) Rx(-pi/2)
             np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]),      # Rz(pi) Rx(pi/2)
             np.diag([1.0, -1.0, -1.0])]                                           # Rx(pi)
    e = random_rotation(rng) if rng.random() < 0.5 else exact[rng.integers(3)]
    angles = frames.frame_angles(*map(float, e.flatten())) if decomposed else None
    joint = SimpleNamespace(joint_frames=((-1, prismatic, *map(float, e.flatten()), *map(float, rng.normal(size=3))),),
                            joint_frame_angles=(angles,))
    [steps] = kinematics.joint_steps(joint, [float(rng.uniform(-3.0, 3.0))])
    return steps


def spatial_inertia_matrix(inertia):
    """The 6 x 6 matrix [[J, h x], [(h x)^T, m 1]] of a rigid body's inertia (m, h, J) (Featherstone eq. 2.63)."""
    m, hx, hy, hz, jxx, jxy, jxz, jyy, jyz, jzz = inertia
    h = np.array([[0.0, -hz, hy], [hz, 0.0, -hx], [-hy, hx, 0.0]])
    return np.block([[np.array([[jxx, jxy, jxz], [jxy, jyy, jyz], [jxz, jyz, jzz]]), h], [h.T, m * np.eye(3)]])


@pytest.mark.parametrize("prismatic", [True, False])
@pytest.mark.parametrize("decomposed", [True, False])
def test_transforms_along_the_steps_are_one_plucker_transform_and_its_dual(prismatic, decomposed):
    # the maths of the transforms along a joint's steps: with X the motion transform from the parent's
    # frame to the child's (motion_to_child), a force goes to the parent by X^T (force_to_parent: the
    # power f . v is the same in both frames) and an inertia by X^T I X (rigid_inertia_to_parent,
    # articulated_inertia_to_parent), for every kind of step: plane rotations (also exact quarter turns),
    # a 3 x 3 rotation and shifts of the origin
    rng = np.random.default_rng(21 + 2 * prismatic + decomposed)
    for _ in range(20):
        steps = random_steps(rng, prismatic, decomposed)
        columns = np.array([frames.motion_to_child(steps, tuple(np.eye(6)[k])) for k in range(6)]).T   # X
        force = tuple(rng.normal(size=6))
        motion = tuple(rng.normal(size=6))
        assert abs(np.dot(frames.force_to_parent(steps, force), motion)
                   - np.dot(force, frames.motion_to_child(steps, motion))) <= 1e-13
        a = random_rotation(rng)
        rigid = (2.0, *rng.normal(size=3), *(a @ np.diag([0.3, 0.4, 0.5]) @ a.T)[np.triu_indices(3)])
        expected = columns.T @ spatial_inertia_matrix(rigid) @ columns
        parent = spatial_inertia_matrix(frames.rigid_inertia_to_parent(steps, rigid))
        assert np.abs(parent - expected).max() <= 1e-14 * np.abs(expected).max()
        g = rng.normal(size=(6, 6))
        articulated = g @ g.T
        art = tuple(articulated[np.triu_indices(3)]) + tuple(articulated[:3, 3:].flatten()) + tuple(
            articulated[3:, 3:][np.triu_indices(3)])
        moved, moved_force = frames.articulated_inertia_to_parent(steps, art, force)
        a6 = np.zeros((6, 6))
        a6[:3, :3][np.triu_indices(3)] = moved[:6]
        a6[:3, :3] = np.triu(a6[:3, :3]) + np.triu(a6[:3, :3], 1).T
        a6[:3, 3:] = np.reshape(moved[6:15], (3, 3))
        a6[3:, :3] = a6[:3, 3:].T
        a6[3:, 3:][np.triu_indices(3)] = moved[15:]
        a6[3:, 3:] = np.triu(a6[3:, 3:]) + np.triu(a6[3:, 3:], 1).T
        expected = columns.T @ articulated @ columns
        assert np.abs(a6 - expected).max() <= 1e-14 * np.abs(expected).max()
        assert np.abs(np.array(moved_force) - np.array(frames.force_to_parent(steps, force))).max() == 0.0


@pytest.mark.parametrize("name", ["spatial", "random-6-7", "random-7-8"])
def test_turned_body_frames_take_the_first_childs_turn_out_of_its_transform(name):
    # frames.turned_body_frames: a body's frame turned about its axis by its first child's a (E = Rz(a)
    # Rx(alpha) Rz(b)) leaves that child's transform without Rz(a) (or a half turn, which costs nothing:
    # the decomposition keeps b within (-pi/2, pi/2]); the body-frame algorithms, which
    # use the turned frames, match pinocchio (the tests above)
    _, model = robot(name)
    turned, angles, turns = frames.turned_body_frames(tuple(e[:14] for e in model.kinematic_tree))
    assert turned == model.joint_frames and any(turn != 0.0 for turn in turns)
    firsts = {}
    for k, p in enumerate(model.parents):
        firsts.setdefault(p, k)
    for p in range(model.n):
        if p not in firsts:
            assert turns[p] == 0.0          # a body without a child is not turned
    for p, k in firsts.items():
        if p >= 0 and turns[p] != 0.0:
            assert angles[k] is not None and angles[k][0] in ((1.0, 0.0), (-1.0, 0.0))   # none or a half turn


def test_joint_frame_angles_give_the_frame_back():
    # E = Rz(a) Rx(alpha) Rz(b): to 1e-15 where given, exact for quarter turns (which then fold)
    rng = np.random.default_rng(12)
    for _ in range(200):
        e = random_rotation(rng)
        angles = frames.frame_angles(*e.flatten())
        assert angles is not None
        (ca, sa), (cal, sal), b = angles
        rz = lambda c, s: np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cal, -sal], [0.0, sal, cal]])
        assert np.abs(rz(ca, sa) @ rx @ rz(math.cos(b), math.sin(b)) - e).max() <= 1e-15
        assert abs(math.hypot(ca, sa) - 1.0) <= 2.0 ** -52       # a's cosine and sine normalised
    assert frames.frame_angles(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0) == ((1.0, 0.0), (0.0, 1.0), 0.0)
    assert frames.frame_angles(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0) == ((1.0, 0.0), (0.0, -1.0), 0.0)
    c, s = math.cos(0.3), math.sin(0.3)
    assert frames.frame_angles(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0) == ((c, s), (1.0, 0.0), 0.0)   # about z only
    # "to 1e-15": an entry off by 1e-15 is given back, one off by more is not
    assert frames.frame_angles(1.0, 1e-15, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0) == ((1.0, 0.0), (1.0, 0.0), 0.0)
    assert frames.frame_angles(1.0, 2e-15, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0) is None
    assert frames.frame_angles(1.0, 0.0, 2e-15, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0) is None     # any entry of E


def test_exact_snaps_within_1e_15_of_0_and_plus_minus_1_only():
    for value in (0.0, 1.0, -1.0):
        for offset in (2.0 ** -53, -(2.0 ** -53), 2.0 ** -52, -(2.0 ** -52), 2.0 ** -50, -(2.0 ** -50)):
            assert frames.exact(value + offset) == value, (value, offset)      # 2^-50 = 8.9e-16: exact sums
        for offset in (3e-15, -3e-15, 1e-9):
            assert frames.exact(value + offset) == value + offset
    assert frames.exact(0.5) == 0.5 and frames.exact(math.cos(1e-9)) == 1.0 and frames.exact(math.sin(1e-9)) == math.sin(1e-9)
    # a quarter or half turn: both of (c, s) exact; the cosine of a small angle rounds to 1.0, its sine does not
    assert frames.exact_pair(0.0, -1.0) and frames.exact_pair(-1.0, 0.0) and frames.exact_pair(1.0, 0.0)
    assert not frames.exact_pair(math.cos(1e-9), math.sin(1e-9)) and not frames.exact_pair(math.sin(1e-9), math.cos(1e-9))
    assert not frames.exact_pair(0.6, 0.8)


@pytest.mark.parametrize("origin", [(0.1, -0.2, 0.3), (0.0, -0.2, 0.0), (0.3, 0.0, 0.0), (0.0, 0.0, 0.3), (0.0, 0.0, 0.0)])
@pytest.mark.parametrize("prismatic", [True, False])
@pytest.mark.parametrize("b", [1.0, 0.0, -0.4])
def test_joint_steps_compose_to_the_joint_frame(prismatic, b, origin):
    # kinematics.joint_steps: undone by frames.motion_to_child, the steps of a joint take a motion (w, v)
    # in the parent's frame into the child's, whose axes are R = E Rz(q) (revolute) or E (prismatic)
    # and whose origin is at o = t (revolute) or t + q E z (prismatic), E = Rz(a) Rx(alpha) Rz(b):
    # w' = R^T w, v' = R^T (v + w x o); b = 1.0 exactly among them; the joint frame's origin t on
    # one axis, on all, or none
    from types import SimpleNamespace
    rz = lambda angle: np.array([[math.cos(angle), -math.sin(angle), 0.0], [math.sin(angle), math.cos(angle), 0.0],
                                 [0.0, 0.0, 1.0]])
    al = 0.7
    rx = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(al), -math.sin(al)], [0.0, math.sin(al), math.cos(al)]])
    e = rz(0.3) @ rx @ rz(b)
    angles = frames.frame_angles(*e.flatten())
    assert angles is not None and abs(angles[2] - b) <= 1e-15 and (angles[2] == b or b != 1.0)
    q = 0.45
    model = SimpleNamespace(joint_frames=((-1, prismatic, *map(float, e.flatten()), *origin),),
                            joint_frame_angles=(angles,))
    [steps] = kinematics.joint_steps(model, [q])
    rotation = e if prismatic else e @ rz(q)
    o = np.array(origin) + (q * e[:, 2] if prismatic else 0.0)
    for k in range(6):
        motion = np.eye(6)[k]
        w, v = motion[:3], motion[3:]
        expected = np.concatenate([rotation.T @ w, rotation.T @ (v + np.cross(w, o))])
        assert np.abs(np.array(frames.motion_to_child(steps, tuple(motion))) - expected).max() <= 1e-15


def test_gravity_only_at_rest():
    """At q' = 0 the bias is G(q) alone, and it changes sign with gravity."""
    _, model = robot("ur5")
    flipped = with_parameters(model, gravity=[-x for x in model.gravity])
    q = [0.3, -1.1, 0.7, 0.2, 1.4, -0.5]
    g = rnea.bias_forces(model, q, [0.0] * 6)
    assert relative_error(rnea.bias_forces(flipped, q, [0.0] * 6), [-x for x in g]) <= 1e-14
    weightless = with_parameters(model, gravity=[0.0, 0.0, 0.0])
    assert rnea.bias_forces(weightless, q, [0.0] * 6) == [0.0] * 6


# --------------------------------------------------------------------------------------------
# The paper's arm against eq. (40)

def paper_arm():
    return load_urdf(PAPER, gravity=PAPER_GRAVITY, armature=(TRUE_ARM.J1, TRUE_ARM.J2))


def test_paper_arm_is_eq_40():
    model = paper_arm()
    nominal = with_parameters(model, mass_scale=0.8)       # the controllers' 80 % model
    assert nominal.masses == pytest.approx((NOMINAL_ARM.m1, NOMINAL_ARM.m2), rel=1e-15)
    assert nominal.armature == (5.0, 5.0)
    rng = np.random.default_rng(40)
    for q, dq, _, tau in states(model, rng):
        for arm, params in ((model, TRUE_ARM), (nominal, NOMINAL_ARM)):
            k = ArmConstants.of(params)
            m11, m12, m22 = inertia_matrix(q[1], k)
            assert relative_error(crba.mass_matrix(arm, q), [[m11, m12], [m12, m22]]) <= 1e-12
            assert relative_error(rnea.bias_forces(arm, q, dq), bias_torque(*q, *dq, k)) <= 1e-12
            assert relative_error(aba.forward_dynamics(arm, q, dq, tau),
                                  joint_acceleration(*q, *dq, *tau, k)) <= 1e-12


def test_paper_arm_needs_its_gravity():
    """The documented trap: with the loader's default gravity (along the joint axes) G = 0."""
    model = load_urdf(PAPER)
    assert model.gravity == DEFAULT_GRAVITY
    assert rnea.bias_forces(model, [1.0, 0.5], [0.0, 0.0]) == pytest.approx([0.0, 0.0], abs=1e-15)
    g = rnea.bias_forces(paper_arm(), [1.0, 0.5], [0.0, 0.0])
    assert g == pytest.approx(bias_torque(1.0, 0.5, 0.0, 0.0, ArmConstants.of(TRUE_ARM)), rel=1e-13)


# --------------------------------------------------------------------------------------------
# The loader: order, merging, conventions

def test_spatial_arm_order_and_merging_match_pinocchio_bodies():
    """Depth-first order, and each merged body (mass, COM, inertia about the COM) equal to pinocchio's."""
    text, model = robot("spatial")
    assert model.joint_names == ("turret_joint", "lift_joint", "elbow_joint", "wrist_joint", "side_joint")
    assert model.parents == (-1, 0, 1, 2, 0)
    assert model.joint_types == ("revolute", "prismatic", "continuous", "revolute", "revolute")
    assert model.body_names == ("turret", "slider", "forearm", "hand", "side")
    bodies = [j["body"] for j in model.to_dict()["joints"]]
    assert [b["links"] for b in bodies] == [["turret"], ["slider", "bracket"], ["forearm"], ["hand", "tool"],
                                            ["side", "side_weight"]]
    ref = Pinocchio(text, model)
    for name, body in zip(model.joint_names, bodies):
        inertia = ref.model.inertias[ref.model.getJointId(name)]
        assert body["mass"] == pytest.approx(inertia.mass, rel=1e-14)
        np.testing.assert_allclose(body["com"], inertia.lever, rtol=0, atol=1e-14)
        np.testing.assert_allclose(body["inertia"], inertia.inertia, rtol=0, atol=1e-14)


def test_ur5_is_the_published_arm():
    _, model = robot("ur5")
    assert model.joint_names == ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                                 "wrist_2_joint", "wrist_3_joint")
    assert model.masses == (3.7, 8.393, 2.275, 1.219, 1.219, 0.1879)
    assert model.limits[0] == {"lower": -2 * math.pi, "upper": 2 * math.pi, "effort": 150.0, "velocity": math.pi}
    # the flange (DH frame 6) at q = 0 from the DH table: T = prod Rz(0) Tz(d) Tx(a) Rx(alpha)
    dh = [(0, 0.089159, math.pi / 2), (-0.425, 0, 0), (-0.39225, 0, 0), (0, 0.10915, math.pi / 2),
          (0, 0.09465, -math.pi / 2), (0, 0.0823, 0)]
    t = np.eye(4)
    for a, d, alpha in dh:
        step = np.eye(4)
        step[:3, :3] = rpy_matrix((alpha, 0, 0))
        step[:3, 3] = (a, 0, d)
        t = t @ step
    ref = Pinocchio(UR5.read_text(), model)
    pin.framesForwardKinematics(ref.model, ref.data, ref.q([0.0] * 6))
    flange = ref.data.oMf[ref.model.getFrameId("wrist_3_dh")]
    np.testing.assert_allclose(flange.homogeneous, t, atol=1e-12)


def test_rpy_is_fixed_axis_roll_pitch_yaw():
    roll, pitch, yaw = 0.3, -0.7, 1.1
    rx = np.array([[1, 0, 0], [0, math.cos(roll), -math.sin(roll)], [0, math.sin(roll), math.cos(roll)]])
    ry = np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]])
    rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    np.testing.assert_allclose(rpy_matrix((roll, pitch, yaw)), rz @ ry @ rx, atol=1e-15)
    if pin is not None:
        np.testing.assert_allclose(rpy_matrix((roll, pitch, yaw)), pin.rpy.rpyToMatrix(roll, pitch, yaw), atol=1e-15)


def test_link_without_inertial_is_massless():
    text = GOOD.replace("""    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/>
    </inertial>
""", "")
    model = load_urdf(text)
    assert model.masses == (1.0, 0.0)
    with pytest.raises(ValueError, match="joint 'j2' has articulated inertia 0.0"):
        aba.forward_dynamics(model, [0.2, 0.1], [0.0, 0.0], [0.0, 0.0])     # moves nothing: M singular
    with_rotor = with_parameters(model, armature=[0.0, 0.1])
    assert all(map(math.isfinite, aba.forward_dynamics(with_rotor, [0.2, 0.1], [0.0, 0.0], [0.0, 0.0])))


def test_mimic_is_ignored_with_a_warning():
    text = GOOD.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/>\n    <mimic joint="j1" multiplier="2"/>')
    with pytest.warns(URDFWarning, match=r"line 22: <mimic> of joint 'j2' is ignored"):
        model = load_urdf(text)
    assert model.joint_names == ("j1", "j2")
    if pin is not None:                      # pinocchio's default (mimic=False) does the same
        ref = Pinocchio(text, model)
        assert relative_error(crba.mass_matrix(model, [0.3, -0.4]), ref.mass_matrix([0.3, -0.4])) <= TOLERANCE


# --------------------------------------------------------------------------------------------
# URDF errors: each names the element and its line

GOOD = """<?xml version="1.0"?>
<robot name="t">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="l1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0.1 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="j2" type="continuous">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="l2">
    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/>
    </inertial>
  </link>
</robot>
"""

L2_INERTIA = '<inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/>'
LOOSE_LINK = '  <link name="l2">'

# (replace this, with that, expected message fragments, the line the error must point at: a marker in the bad text)
BAD = {
    "malformed XML": ('<mass value="1.0"/>', '<mass value="1.0">', ["malformed XML", "mismatched tag"],
                      "    </inertial>"),
    "no robot": (('<robot name="t">', "</robot>"), ('<robto name="t">', "</robto>"),
                 ["<robto name=\"t\">", "not <robot>"], "<robto"),
    "floating joint": ('<joint name="j2" type="continuous">', '<joint name="j2" type="floating">',
                       ['<joint name="j2">', 'type "floating" is not supported'], '<joint name="j2"'),
    "planar joint": ('<joint name="j2" type="continuous">', '<joint name="j2" type="planar">',
                     ['<joint name="j2">', 'type "planar" is not supported'], '<joint name="j2"'),
    "unknown joint type": ('type="continuous"', 'type="ball"', ['<joint name="j2">', "unknown joint type 'ball'"],
                           '<joint name="j2"'),
    "closed chain": (LOOSE_LINK, '  <joint name="j3" type="revolute">\n    <parent link="base"/>\n'
                                 '    <child link="l2"/>\n  </joint>\n' + LOOSE_LINK,
                     ['<joint name="j3">', "link 'l2' already has a parent, joint 'j2' (line 17)",
                      "closed kinematic chains are not supported"], '<joint name="j3"'),
    "missing parent link": ('<parent link="l1"/>', '<parent link="l9"/>',
                            ['<parent> in <joint name="j2">: parent link \'l9\' is not defined'], '<parent link="l9"'),
    "missing child link": ('<child link="l2"/>', '<child link="l7"/>',
                           ['<child> in <joint name="j2">: child link \'l7\' is not defined'], '<child link="l7"'),
    "negative mass": ('<mass value="0.5"/>', '<mass value="-0.5"/>',
                      ['<mass> in <link name="l2">: negative mass -0.5 kg'], '<mass value="-0.5"'),
    "negative mass on the base link": ('<link name="base"/>', '<link name="base"><inertial><mass value="-2"/>'
                                       '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>',
                                       ['<mass> in <link name="base">: negative mass -2.0 kg'], '<mass value="-2"'),
    "inertia not positive semi-definite": (L2_INERTIA, L2_INERTIA.replace('ixx="0.002"', 'ixx="-0.002"'),
                                           ['<inertia> in <link name="l2">: physically impossible inertia',
                                            "not positive semi-definite"],
                                           'ixx="-0.002"'),
    "inertia against the triangle inequality": (L2_INERTIA, L2_INERTIA.replace('izz="0.001"', 'izz="0.005"'),
                                                ['<inertia> in <link name="l2">: physically impossible inertia',
                                                 "violate the triangle inequality"],
                                                'izz="0.005"'),
    "no moving joint": (('type="revolute"', 'type="continuous"'), ('type="fixed"', 'type="fixed"'),
                        ['<robot name="t">', "has no moving joint"], "<robot"),
    "zero axis": ('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>', ['<axis> in <joint name="j2">: has zero length'],
                  '<axis xyz="0 0 0"'),
    "bad number": ('xyz="0.2 0 0"', 'xyz="0.2 zero 0"',
                   ['<origin> in <joint name="j2">: attribute xyz="0.2 zero 0" is not 3 number(s)'], "zero"),
    "xacro file": (LOOSE_LINK, '  <xacro:property name="l" value="1"/>\n' + LOOSE_LINK,
                   ["<xacro:property name=\"l\">", "unexpanded xacro"], "<xacro:property"),
    "two roots": (LOOSE_LINK, '  <link name="orphan"/>\n' + LOOSE_LINK,
                  ['<robot name="t">', "2 root links", "'orphan'"], "<robot"),
    "detached loop": (LOOSE_LINK, '  <link name="a"/>\n  <link name="b"/>\n'
                                  '  <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>\n'
                                  '  <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint>\n'
                      + LOOSE_LINK, ['<link name="a">', "not connected to the root link"], '<link name="a"'),
    "duplicate link": (LOOSE_LINK, '  <link name="l1"/>\n' + LOOSE_LINK,
                       ['<link name="l1">', "duplicate link name (first defined on line 10)"], '<link name="l1"/>'),
    "inertial without mass": ('<mass value="0.5"/>', '', ['<inertial> in <link name="l2">: has no <mass>'],
                              "    <inertial>\n      \n"),
}


def line_of(text, marker):
    return text[:text.index(marker)].count("\n") + 1


@pytest.mark.parametrize("case", sorted(BAD))
def test_urdf_error_names_element_and_line(case):
    old, new, fragments, marker = BAD[case]
    text = GOOD
    for a, b in ([(old, new)] if isinstance(old, str) else zip(old, new)):
        assert a in text
        text = text.replace(a, b, 1)
    line = line_of(text, marker)
    with pytest.raises(URDFError) as info:
        load_urdf(text)
    message = str(info.value)
    assert message.startswith(f"<string>, line {line}"), message
    for fragment in fragments:
        assert fragment in message, message
    assert info.value.line == line
    assert isinstance(info.value, ValueError)


def test_urdf_error_names_the_file(tmp_path):
    path = tmp_path / "broken_arm.urdf"
    path.write_text(GOOD.replace('<mass value="0.5"/>', '<mass value="-0.5"/>'))
    with pytest.raises(URDFError, match=r"^broken_arm\.urdf, line 25: <mass> in <link name=\"l2\">: negative mass"):
        load_urdf(path)
    with pytest.raises(URDFError, match=r"^broken_arm\.urdf, line 25"):
        load_urdf(str(path))


def test_good_urdf_loads():
    model = load_urdf(GOOD)
    assert model.joint_names == ("j1", "j2") and model.joint_types == ("revolute", "continuous")
    assert model.limits == ({"lower": -1.0, "upper": 1.0, "effort": 1.0, "velocity": 1.0}, None)


def test_robot_identifier():
    assert robot_identifier("ur5") == "ur5"
    assert robot_identifier("ur5e (left)") == "ur5e__left_"
    assert robot_identifier("6dof-arm") == "_6dof_arm"
    assert robot_identifier("Bras articulé") == "Bras_articule"
    assert robot_identifier("") == "robot"
    assert robot_identifier("class") == "class_" and robot_identifier("int") == "int_"
    for name in ("ur5e (left)", "6dof-arm", "Bras articulé", "class", "a.b/c"):
        assert robot_identifier(name).isidentifier() and robot_identifier(name).isascii()


# --------------------------------------------------------------------------------------------
# Parameters and the model dict

def scaled_pinocchio_inertia(inertia, ratio):
    return pin.Inertia(inertia.mass * ratio, inertia.lever, inertia.inertia * ratio)


def test_mass_change_matches_pinocchio_with_scaled_inertia():
    """masses=...: the body keeps its COM and its inertia tensor scales with its mass (same for pinocchio)."""
    text, model = robot("ur5")
    changed = with_parameters(model, masses={"forearm_link": 3.0, "wrist_3_joint": 0.5})
    assert changed.masses == (3.7, 8.393, 3.0, 1.219, 1.219, 0.5)
    assert model.masses[2] == 2.275                                    # the original is untouched
    by_index = with_parameters(model, masses=[None, None, 3.0, None, None, 0.5])
    assert by_index == changed
    ref = Pinocchio(text, changed)
    for name, old, new in (("elbow_joint", 2.275, 3.0), ("wrist_3_joint", 0.1879, 0.5)):
        jid = ref.model.getJointId(name)
        ref.model.inertias[jid] = scaled_pinocchio_inertia(ref.model.inertias[jid], new / old)
    rng = np.random.default_rng(7)
    for q, dq, _, tau in states(model, rng, 20):
        assert relative_error(crba.mass_matrix(changed, q), ref.mass_matrix(q)) <= TOLERANCE
        assert relative_error(rnea.bias_forces(changed, q, dq), ref.nle(q, dq)) <= TOLERANCE
        assert relative_error(aba.forward_dynamics(changed, q, dq, tau), ref.aba(q, dq, tau)) <= TOLERANCE


def test_mass_scale_scales_all_bodies_but_not_armature():
    text, model = robot("spatial")
    nominal = with_parameters(model, mass_scale=0.8)
    assert nominal.masses == pytest.approx([0.8 * m for m in model.masses], rel=1e-15)
    assert nominal.armature == model.armature
    ref = Pinocchio(text, nominal)
    for k in range(1, ref.model.njoints):
        ref.model.inertias[k] = scaled_pinocchio_inertia(ref.model.inertias[k], 0.8)
    rng = np.random.default_rng(8)
    for q, dq, _, _ in states(model, rng, 20):
        assert relative_error(crba.mass_matrix(nominal, q), ref.mass_matrix(q)) <= TOLERANCE
        assert relative_error(rnea.bias_forces(nominal, q, dq), ref.nle(q, dq)) <= TOLERANCE
    # without armature, M, C and G are linear in a uniform mass scale
    bare = with_parameters(model, armature=[0.0] * model.n)
    half = with_parameters(bare, mass_scale=0.5)
    q, dq = [0.1, 0.2, 0.3, -0.4, 0.5], [1.0, -0.5, 0.3, 0.2, -1.0]
    assert relative_error(crba.mass_matrix(half, q), 0.5 * np.array(crba.mass_matrix(bare, q))) <= 1e-14
    assert relative_error(rnea.bias_forces(half, q, dq), 0.5 * np.array(rnea.bias_forces(bare, q, dq))) <= 1e-14


def test_with_parameters_errors():
    _, model = robot("ur5")
    with pytest.raises(ValueError, match="masses: 'nose' is neither a moving joint nor a body"):
        with_parameters(model, masses={"nose": 1.0})
    with pytest.raises(ValueError, match="masses: expected 6 values"):
        with_parameters(model, masses=[1.0, 2.0])
    with pytest.raises(ValueError, match="mass of body 'upper_arm_link': must be >= 0"):
        with_parameters(model, masses=[None, -1.0, None, None, None, None])
    with pytest.raises(ValueError, match=r"joints\[1\] \('shoulder_lift_joint'\)\.armature: must be >= 0"):
        with_parameters(model, armature=[0, -1, 0, 0, 0, 0])


def test_massless_body_given_a_mass_becomes_a_point_mass():
    model = load_urdf(GOOD.replace('<mass value="0.5"/>', '<mass value="0.0"/>'))
    heavy = with_parameters(model, masses=[None, 2.0])
    body = heavy.to_dict()["joints"][1]["body"]
    assert body["mass"] == 2.0
    assert body["inertia"] == [[0.002, 0.0, 0.0], [0.0, 0.002, 0.0], [0.0, 0.0, 0.001]]


def test_model_dict_is_a_python_literal():
    _, model = robot("spatial")
    again = RobotModel.from_dict(ast.literal_eval(repr(model.to_dict())))
    assert again == model
    q, dq, tau = [0.1, 0.2, -0.3, 0.4, 0.5], [0.3, -0.2, 0.1, 0.5, -0.4], [1.0, 2.0, -1.0, 0.5, 0.2]
    assert aba.forward_dynamics(again, q, dq, tau) == aba.forward_dynamics(model, q, dq, tau)


def model_dict_with(change):
    data = load_urdf(GOOD).to_dict()
    change(data)
    return data


@pytest.mark.parametrize("change, message", [
    (lambda d: d["joints"][0].update(type="ball"), r"joints\[0\] \('j1'\)\.type: 'ball' is not one of"),
    (lambda d: d["joints"][0].update(parent=1), r"joints\[0\] \('j1'\)\.parent: expected -1 .* got 1"),
    (lambda d: d["joints"][1].update(axis=[0, 0, 0]), r"joints\[1\] \('j2'\)\.axis: has zero length"),
    (lambda d: d["joints"][1]["origin"].update(rotation=[[1, 0, 0], [0, 1, 0], [0, 0, -1]]),
     r"joints\[1\] \('j2'\)\.origin\.rotation: not a rotation matrix"),
    (lambda d: d["joints"][1]["body"].update(mass=-1), r"joints\[1\] \('j2'\)\.body\.mass: must be >= 0"),
    (lambda d: d["joints"][1]["body"].update(inertia=[[1, 0, 0], [0, 1, 0], [0, 0, 3]]),
     r"joints\[1\] \('j2'\)\.body\.inertia: the principal moments .* violate the triangle inequality"),
    (lambda d: d["joints"][1].update(name="j1"), r"joints: duplicate joint names \['j1'\]"),
    (lambda d: d.update(gravity=[0, 0]), r"gravity: expected 3 numbers"),
    (lambda d: d["joints"][0].update(limits={"lower": 1.0, "upper": -1.0, "effort": None, "velocity": None}),
     r"joints\[0\] \('j1'\)\.limits: lower 1.0 > upper -1.0"),
    (lambda d: d["joints"][0].update(stiffness=3), r"joints\[0\]: unknown keys \['stiffness'\]"),
])
def test_model_dict_errors(change, message):
    with pytest.raises(ValueError, match=message):
        RobotModel.from_dict(model_dict_with(change))


def test_state_length_is_checked():
    _, model = robot("ur5")
    with pytest.raises(ValueError, match="q has 5 entries but robot 'ur5' has 6 joints"):
        crba.mass_matrix(model, [0.0] * 5)
    with pytest.raises(ValueError, match="tau has 7 entries"):
        aba.forward_dynamics(model, [0.0] * 6, [0.0] * 6, [0.0] * 7)


def test_friction_torque_opposes_motion():
    _, model = robot("spatial")
    assert model.damping == (0.5, 20.0, 0.0, 0.0, 0.0) and model.friction == (0.2, 5.0, 0.0, 0.0, 0.0)
    assert friction_torque(model, [2.0, -0.1, 3.0, 0.0, 0.0]) == [-0.5 * 2.0 - 0.2, -20.0 * -0.1 + 5.0,
                                                                   0.0, 0.0, 0.0]
    assert friction_torque(model, [0.0] * 5) == [0.0] * 5


TWO_ARMS = ROOT / "tests" / "robots" / "two_arms.urdf"


@pytest.mark.parametrize("name", ROBOTS + ["two_arms"])
def test_base_subtree_roots_are_pinocchios_first_support_joints(name):
    # The robot arm FMU declares ddq[i] on the knowns of joint i's subtree off the base only; the
    # reference is pinocchio's support chain (universe, the joint off the base, ..., the joint), and
    # the maths it stands for: M(q) is zero between joints of different subtrees.  Catches a joint
    # whose parent is joint 0 taken for one off the base (parent <= 0), or a wrong root.
    if name == "two_arms":
        text = TWO_ARMS.read_text()
        model = load_urdf(TWO_ARMS)
    else:
        text, model = robot(name)
    ref = Pinocchio(text, model)
    ours = {name: index for index, name in enumerate(model.joint_names)}
    expected = [ours[ref.model.names[ref.model.supports[ref.model.getJointId(joint)][1]]]
                for joint in model.joint_names]
    roots = base_subtree_roots(model.parents)
    assert roots == expected
    rng = np.random.default_rng(len(name))
    m = ref.mass_matrix(rng.uniform(-2.0, 2.0, model.n))
    for i in range(model.n):
        for j in range(model.n):
            if roots[i] != roots[j]:
                assert m[i, j] == 0.0, (i, j)


def test_runtime_modules_use_the_standard_library_only():
    modules = [f"fmu_plant.robot_arm.{name}" for name in ("model", "frames", "kinematics", "crba", "rnea", "aba",
                                                            "ltdl", "friction", "generated", "urdf")]
    code = (f"import sys\nimport {', '.join(modules)}, fmu_common.linalg\n"
            "from fmu_plant.robot_arm import aba, crba, friction, kinematics, ltdl\n"
            f"m = fmu_plant.robot_arm.urdf.load_urdf({str(UR5)!r})\n"
            "aba.forward_dynamics(m, [0.1] * 6, [0.2] * 6, friction.friction_torque(m, [0.3] * 6))\n"
            "crba.mass_matrix_and_bias(m, [0.1] * 6, [0.2] * 6)\n"
            "ltdl.ltdl_forward_dynamics(m, kinematics.body_frame_kinematics(m, [0.1] * 6), [0.2] * 6, [0.3] * 6)\n"
            "bad = sorted(k for k in sys.modules if k.split('.')[0] in ('numpy', 'scipy', 'pinocchio'))\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT,
                   env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


# --------------------------------------------------------------------------------------------
# fmu_common.linalg against numpy

def random_spd(rng, n):
    b = rng.normal(size=(n, n))
    return b @ b.T + 0.5 * np.eye(n)


@pytest.mark.parametrize("n", range(1, 11))
def test_linalg_matches_numpy(n):
    rng = np.random.default_rng(100 + n)
    for _ in range(10):
        a = random_spd(rng, n)
        b = rng.normal(size=n)
        low = linalg.cholesky(a.tolist())
        assert relative_error(low, np.linalg.cholesky(a)) <= 1e-12
        assert relative_error(linalg.cholesky_solve(low, b.tolist()), np.linalg.solve(a, b)) <= 1e-12
        assert relative_error(linalg.solve_spd(a.tolist(), b.tolist()), np.linalg.solve(a, b)) <= 1e-12
        inverse = linalg.inverse_spd(a.tolist())
        assert relative_error(inverse, np.linalg.inv(a)) <= 1e-12
        assert inverse == linalg.transpose(inverse)
        assert relative_error(linalg.symmetric_eigenvalues(a.tolist()), np.linalg.eigvalsh(a)) <= 1e-13
        indefinite = rng.normal(size=(n, n))
        indefinite = indefinite + indefinite.T
        assert relative_error(linalg.symmetric_eigenvalues(indefinite.tolist()),
                              np.linalg.eigvalsh(indefinite)) <= 1e-13
        general = rng.normal(size=(n, n + rng.integers(-n + 1, 3)))
        assert abs(linalg.spectral_norm(general.tolist()) - np.linalg.norm(general, 2)) <= 1e-12 * np.linalg.norm(
            general, 2)
        assert relative_error(linalg.matvec(general.tolist(), np.ones(general.shape[1]).tolist()),
                              general @ np.ones(general.shape[1])) <= 1e-14
        assert relative_error(linalg.matmul(general.tolist(), general.T.tolist()), general @ general.T) <= 1e-14
        assert linalg.transpose(general.tolist()) == general.T.tolist()


def test_eigenvalues_keep_small_ones_accurate():
    """A graded matrix (eigenvalues 1, 1e-3, 1e-8): every eigenvalue to 1e-14 of the largest."""
    rng = np.random.default_rng(3)
    r = random_rotation(rng)
    values = np.array([1e-8, 1e-3, 1.0])
    a = r @ np.diag(values) @ r.T
    assert relative_error(linalg.symmetric_eigenvalues(a.tolist()), values) <= 1e-14


@pytest.mark.parametrize("call, message", [
    (lambda: linalg.cholesky([[1.0, 2.0, 3.0], [2.0, 1.0, 0.0]]), "not square: 2 x 3"),
    (lambda: linalg.cholesky([[1.0, 2.0], [2.0, 1.0]]), "not positive definite: pivot 1"),
    (lambda: linalg.cholesky([[1.0, 0.5], [0.0, 1.0]]), r"not symmetric: entry \(1, 0\)"),
    (lambda: linalg.solve_spd([[4.0, 0.0], [0.0, -1.0]], [1.0, 1.0]), "not positive definite: pivot 1"),
    (lambda: linalg.inverse_spd([[0.0]]), "not positive definite: pivot 0"),
    (lambda: linalg.symmetric_eigenvalues([[1.0, math.nan], [math.nan, 1.0]]), "non-finite entry nan"),
    (lambda: linalg.symmetric_eigenvalues([[1.0, 2.0]]), "not square: 1 x 2"),
    (lambda: linalg.spectral_norm([[1.0, 2.0], [3.0]]), "ragged"),
    (lambda: linalg.solve_spd([[1.0]], [1.0, 2.0]), "right-hand side has 2 entries"),
    (lambda: linalg.matmul([[1.0, 2.0]], [[1.0, 2.0]]), "left matrix has 2 columns but the right matrix has 1 rows"),
])
def test_linalg_errors(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_linalg_products_identity_and_shape_errors():
    rng = np.random.default_rng(8)
    for rows, cols in ((1, 1), (2, 3), (4, 2), (5, 5)):
        a, x = rng.normal(size=(rows, cols)), rng.normal(size=cols)
        assert relative_error(linalg.matvec(a.tolist(), x.tolist()), a @ x) <= 1e-14
        assert relative_error(linalg.matvec(a.tolist(), [x[0]] + [0.0] * (cols - 1)), a[:, 0] * x[0]) <= 1e-15
    for n in (1, 3):
        assert linalg.identity(n) == np.eye(n).tolist()
    for call, message in [(lambda: linalg.transpose(3.0), "must be a sequence of rows, got float"),
                          (lambda: linalg.transpose([]), "is empty"),
                          (lambda: linalg.transpose([[], []]), "has empty rows"),
                          (lambda: linalg.transpose([[1.0, 2.0], [3.0]]),
                           r"^matrix is ragged: row 0 has 2 entries, row 1 has 1$"),
                          (lambda: linalg.matvec([[1.0, 2.0], [3.0, 4.0]], [1.0]), "2 columns but the vector has 1")]:
        with pytest.raises(ValueError, match=message):
            call()


def test_linalg_symmetry_tolerance_is_1e_10_of_the_largest_entry():
    # |a_ij - a_ji| up to 1e-10 max|a| is symmetric (the check is relative to the largest entry), beyond is not
    scale = 4.0
    at_the_limit = [[scale, 0.0], [1e-10 * scale, scale]]
    assert linalg.cholesky(at_the_limit)[1][1] > 0
    assert linalg.cholesky([[4e6, 0.0], [2e-4, 4e6]])[0][0] == 2e3     # 5e-11 relative
    with pytest.raises(ValueError, match="not symmetric"):
        linalg.cholesky([[scale, 0.0], [1.01e-10 * scale, scale]])


def test_jacobi_eigenvalues_with_exact_zeros_and_of_the_zero_matrix():
    # bugs caught: stopping a row at an exact zero off-diagonal entry (a sweep with no rotation then ends
    # the iteration early), and the zero matrix's eigenvalues
    a = [[1.0, 0.0, 1.0], [0.0, 2.0, 0.0], [1.0, 0.0, 3.0]]
    np.testing.assert_allclose(linalg.symmetric_eigenvalues(a), np.linalg.eigvalsh(np.array(a)), rtol=1e-13)
    assert linalg.symmetric_eigenvalues([[0.0, 0.0], [0.0, 0.0]]) == [0.0, 0.0]


def test_spectral_norm_refuses_non_finite_entries():
    with pytest.raises(ValueError, match=r"non-finite entry nan at \(1, 0\)"):
        linalg.spectral_norm([[1.0, 2.0], [float("nan"), 3.0]])


def test_left_sum_adds_from_the_left_as_sum_did_up_to_python_3_11():
    # the models' sums: 3.12's sum() of floats is compensated (its 1e16 + 1.0 - 1e16 is 1.0); left_sum
    # is ((0 + v0) + v1) + ... on every version, as sum() was (0 + -0.0 is +0.0; nothing added is 0)
    assert linalg.left_sum([1e16, 1.0, -1e16]) == 0.0 and math.fsum([1e16, 1.0, -1e16]) == 1.0
    assert [math.copysign(1.0, linalg.left_sum(v)) for v in ([-0.0], [-0.0, -0.0])] == [1.0, 1.0]
    assert linalg.left_sum([]) == 0
    assert linalg.left_sum(x * x for x in (0.1, 0.2, 0.3)) == (0.1 * 0.1 + 0.2 * 0.2) + 0.3 * 0.3
