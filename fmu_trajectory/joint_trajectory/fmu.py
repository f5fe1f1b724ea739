"""``<NAME>_Trajectory.fmu``: the reference of :mod:`fmu_trajectory.joint_trajectory.reference` for each
joint of a robot; after fmi2DoStep(t, h) the outputs belong to t + h."""
from fmu_common.slave import FmuSlave, non_negative, positive
from fmu_plant.robot_arm.joints import Joints, joint_labels, joint_types_of
from fmu_trajectory.joint_trajectory.reference import joint_reference


class JointTrajectory(FmuSlave):
    """Per joint: a minimum-jerk move from q_start to q_goal plus a sine; the build sets :attr:`robot`."""

    #: the baked robot: a :class:`RobotModel` dict (set by the build; only its joints are used)
    robot = None

    def declare(self):
        base = Joints(self.robot)
        labels, zeros, n = joint_labels(base), [0.0] * base.n, base.n
        self.n_joints = n
        self.model_description_text = (f"Joint reference for robot arm {base.name} ({n} joints): per joint a"
                                       " minimum-jerk move from q_start to q_goal plus amplitude"
                                       " sin(2 pi frequency t + phase), analytic derivatives")
        self.output("q_ref", zeros, joint_types_of(base, 0), [f"Reference position of {x}" for x in labels])
        self.output("dq_ref", zeros, joint_types_of(base, 1), [f"Reference velocity of {x}" for x in labels])
        self.output("ddq_ref", zeros, joint_types_of(base, 2), [f"Reference acceleration of {x}" for x in labels])
        self.parameter("q_start", zeros, joint_types_of(base, 0), [f"Start of the move of {x}" for x in labels])
        self.parameter("q_goal", zeros, joint_types_of(base, 0), [f"End of the move of {x}" for x in labels])
        self.parameter("move_start", 0.0, "Time", "Time the moves start", valid=non_negative())
        self.parameter("duration", 2.0, "Time", "Duration of the minimum-jerk moves", valid=positive())
        self.parameter("amplitude", zeros, joint_types_of(base, 0), [f"Amplitude of the sine of {x}" for x in labels])
        self.parameter("frequency", [0.5] * n, "Frequency", [f"Frequency of the sine of {x} [Hz]" for x in labels],
                       valid=non_negative())
        self.parameter("phase", zeros, "Angle", [f"Phase of the sine of {x}" for x in labels])
        for output in ("q_ref", "dq_ref", "ddq_ref"):   # joint i's reference: its own parameters only
            self.set_initial_dependencies(output, ("q_start[{i}]", "q_goal[{i}]", "move_start", "duration",
                                                   "amplitude[{i}]", "frequency[{i}]", "phase[{i}]"))

    def read_parameters(self):
        names = ("q_start", "q_goal", "amplitude", "frequency", "phase")
        self.joints = list(zip(*(self.vector(name) for name in names)))
        self.move_start, self.duration = self.value("move_start"), self.value("duration")

    def _publish(self, t):
        values = [joint_reference(t, q0, q1, self.move_start, self.duration, a, f, p)
                  for q0, q1, a, f, p in self.joints]
        self.set_vector("q_ref", [v[0] for v in values])
        self.set_vector("dq_ref", [v[1] for v in values])
        self.set_vector("ddq_ref", [v[2] for v in values])

    def compute_initial_outputs(self):
        self._publish(self.time)

    def step(self, t, h):
        self._publish(t + h)
