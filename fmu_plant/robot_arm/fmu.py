"""``<NAME>_Arm.fmu``: any fixed-base robot arm from its URDF as an FMI 2.0 co-simulation slave.

The build bakes the robot into a subclass of :class:`RobotArm`.  In each ``fmi2DoStep(t, h)``
``tau + tau_ext`` is held and the dynamics (with friction) integrated with ``ceil(h / max_step)``
equal RK4 sub-steps no longer than ``max_internal_step``.  Variables: docs/robots.md.
"""
from fmu_common.slave import FmuSlave, positive
from fmu_common.traceable import choose, repeat, select
from fmu_plant.robot_arm.generated import checked_forward
from fmu_plant.substeps import checked_substeps
from fmu_plant.robot_arm.joints import joint_labels, joint_types_of
from fmu_plant.robot_arm.parameters import declare_robot_parameters, read_robot_model
from fmu_plant.robot_arm.aba import SingularMassMatrix, forward_dynamics
from fmu_plant.robot_arm.friction import friction_torque
from fmu_plant.robot_arm.model import RobotModel, base_subtree_roots


#: the inputs and parameters of each joint that its subtree's accelerations depend on
PER_JOINT_KNOWNS = ("tau", "tau_ext", "q_start", "dq_start", "mass", "armature", "damping", "friction")


class RobotArm(FmuSlave):
    """A robot arm from a URDF; the build sets :attr:`robot` (a RobotModel dict) on a subclass."""

    #: the baked robot: a :class:`RobotModel` dict (set by the build)
    robot = None
    #: the robot's generated dynamics (fmu_plant/robot_arm/codegen.py, set by the build), or None
    generated = None
    state_attributes = ("state",)

    def declare(self):
        base = self.base = RobotModel.from_dict(self.robot)
        n, labels = base.n, joint_labels(base)
        self.model_description_text = (f"Robot arm {base.name} ({n} joints) from its URDF: rigid-body dynamics"
                                       " (Featherstone's articulated-body algorithm), RK4 inside each step")
        zeros = [0.0] * n
        self.input("tau", zeros, joint_types_of(base, 3), [f"Drive torque or force on {x}" for x in labels])
        self.input("tau_ext", zeros, joint_types_of(base, 3),
                   [f"External torque or force on {x} (added to tau)" for x in labels])
        self.output("q", zeros, joint_types_of(base, 0), [f"Position of {x}" for x in labels])
        self.output("dq", zeros, joint_types_of(base, 1), [f"Velocity of {x}" for x in labels])
        self.output("ddq", zeros, joint_types_of(base, 2),
                    [f"Acceleration of {x} at the end of the step, under the torque held over it" for x in labels])
        declare_robot_parameters(self, base, "true plant")
        self.parameter("q_start", zeros, joint_types_of(base, 0), [f"Initial position of {x}" for x in labels])
        self.parameter("dq_start", zeros, joint_types_of(base, 1), [f"Initial velocity of {x}" for x in labels])
        self.parameter("max_internal_step", 5e-4, "Time", "Longest RK4 sub-step inside a communication step",
                       valid=positive())
        self.state = zeros + zeros
        self.set_initial_dependencies("q", ("q_start[{i}]",))
        self.set_initial_dependencies("dq", ("dq_start[{i}]",))
        # ddq_i = forward dynamics of joint i's subtree off the base: its joints' knowns, and gravity
        roots = base_subtree_roots(base.parents)
        for i in range(n):
            joints = [j + 1 for j in range(n) if roots[j] == roots[i]]
            self.set_initial_dependencies(f"ddq[{i + 1}]", [f"{name}[{j}]" for name in PER_JOINT_KNOWNS
                                                           for j in joints] + ["gravity"])

    def read_parameters(self):
        self.model = model = read_robot_model(self, self.base)
        self.max_internal_step = self.value("max_internal_step")
        # (ok, q'') of the generated dynamics, and whether they apply to these parameters (truth values:
        # the native build follows them without forking); None: the generic algorithm only
        self._generated, self._generated_applies = (checked_forward(model, self.generated)
                                                    if self.generated is not None else (None, False))
        # damping or friction (none in the URDF's default): the torque is tau without 9 list passes a step
        self._frictional = select(any(model.damping), True, any(model.friction))

    def _torque(self, dq, tau):
        return list(choose(self._frictional, lambda: tuple(a + b for a, b in zip(tau, friction_torque(self.model, dq))),
                           lambda: tuple(tau)))

    def _acceleration(self, q, dq, tau):
        """q'' by the generic algorithm, its errors the FMU's."""
        # a position that is not finite (cos of it raises, or is nan): the loop diverged, as when the
        # articulated inertias are not numbers; tested first, so that no cos or sin raises below
        if not all(x - x == 0.0 for x in q):
            self._diverged(tau)
        try:
            return forward_dynamics(self.model, q, dq, self._torque(dq, tau))
        except OverflowError:   # a state or torque too large to compute with: the loop diverged
            self._diverged(tau)
        except SingularMassMatrix as exc:   # a joint that moves nothing
            self.fail(f"at t = {self.time!r}: {exc}")

    def _diverged(self, tau):
        self.fail(f"the closed loop diverged in the step from t = {self.time!r}: the arm's state or torque is"
                  f" too large to compute with (at its start q = {self.vector('q')}, dq = {self.vector('dq')},"
                  f" tau = {tau}); the controller's torques are too large for this arm, or the step size")

    def _applied_torque(self):
        return [a + b for a, b in zip(self.vector("tau"), self.vector("tau_ext"))]

    def _publish(self):
        n = self.base.n
        q, dq, tau = self.state[:n], self.state[n:], self._applied_torque()
        if self._generated is not None:
            ok, ddq = self._generated(q, dq, self._torque(dq, tau))
        if self._generated is None or not select(self._generated_applies, ok, False):
            ddq = self._acceleration(q, dq, tau)
        self.set_vector("q", q)
        self.set_vector("dq", dq)
        self.set_vector("ddq", ddq)

    def compute_initial_outputs(self):
        self.state = self.vector("q_start") + self.vector("dq_start")
        self._publish()

    def step(self, t, h):
        steps = checked_substeps(self, h, self.max_internal_step)
        n, tau = self.base.n, self._applied_torque()
        sub = h / steps
        half, sixth = 0.5 * sub, sub / 6.0

        def rk4(q, v, f):   # one classical RK4 sub-step on (q, q')
            a1 = f(q, v)
            v2 = [x + half * a for x, a in zip(v, a1)]
            a2 = f([x + half * y for x, y in zip(q, v)], v2)
            v3 = [x + half * a for x, a in zip(v, a2)]
            a3 = f([x + half * y for x, y in zip(q, v2)], v3)
            v4 = [x + sub * a for x, a in zip(v, a3)]
            a4 = f([x + sub * y for x, y in zip(q, v3)], v4)
            return ([x + sixth * (y1 + 2.0 * y2 + 2.0 * y3 + y4) for x, y1, y2, y3, y4 in zip(q, v, v2, v3, v4)] +
                    [x + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for x, b1, b2, b3, b4 in zip(v, a1, a2, a3, a4)])

        def generated_substep(_, *carry):   # carry: the state and whether the generated code held so far
            good = carry[-1]

            def f(q, v):
                nonlocal good
                ok, a = self._generated(q, v, self._torque(v, tau))
                good = select(good, ok, False)
                return a
            return rk4(list(carry[:n]), list(carry[n:2 * n]), f) + [good]

        def generic_substep(_, *state):
            return rk4(list(state[:n]), list(state[n:]), lambda q, v: self._acceleration(q, v, tau))

        # loops the native build follows (fmu_common.traceable.repeat: the count is the parameters');
        # where the generated dynamics give up anywhere in the step, it is done again by the generic
        # algorithm, which says what is wrong (or computes what they could not)
        good = False
        if self._generated is not None:
            *state, good = repeat(steps, generated_substep, (*self.state, self._generated_applies))
        if not good:
            state = list(repeat(steps, generic_substep, self.state))
        if not all(x - x == 0.0 for x in state):  # NaN or inf
            self.fail(f"the arm state became non-finite at t = {t + h!r}: {state};"
                      " the torques or the step size are too large for this model")
        self.state = state
        self._publish()
