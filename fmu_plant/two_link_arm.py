"""``TwoLinkArm.fmu``: the arm of eq. (40) as an FMI 2.0 co-simulation slave.

In each ``fmi2DoStep(t, h)`` the inputs ``tau + tau_ext`` are held and the
dynamics are integrated over ``[t, t + h]`` with equal RK4 sub-steps no longer
than ``max_internal_step``; the paper's disturbance d(t), with its 100 Hz
component, is evaluated inside the sub-steps.  The default sub-step (0.5 ms)
keeps q within 1e-8 rad of a solve_ivp reference (rtol 1e-11) over 10 s at a
1 ms communication step (measured: 4.8e-9 rad on a spinning arm; see the tests).
"""
from fmu_common.slave import FmuSlave, positive
from fmu_plant.dynamics import (MAX_SUBSTEPS, TRUE_ARM, ArmConstants, ArmParameters, integrate_held_torque,
                                joint_acceleration, paper_disturbance, substeps)


def declare_arm_parameters(slave, arm, role):
    """Declare ``m1, m2, l1, l2, J1, J2, g`` on ``slave`` with defaults from ``arm``."""
    slave.parameter("m1", arm.m1, "Mass", f"Mass of link 1 ({role})", valid=positive())
    slave.parameter("m2", arm.m2, "Mass", f"Mass of link 2 ({role})", valid=positive())
    slave.parameter("l1", arm.l1, "Length", f"Length of link 1 ({role})", valid=positive())
    slave.parameter("l2", arm.l2, "Length", f"Length of link 2 ({role})", valid=positive())
    slave.parameter("J1", arm.J1, "MomentOfInertia", f"Moment of inertia of link 1 ({role})", valid=positive())
    slave.parameter("J2", arm.J2, "MomentOfInertia", f"Moment of inertia of link 2 ({role})", valid=positive())
    slave.parameter("g", arm.g, "Acceleration", f"Gravitational acceleration ({role})", valid=positive())


def read_arm_parameters(slave):
    """The ``ArmParameters`` currently set on ``slave``."""
    return ArmParameters(*(slave.value(name) for name in ArmParameters._fields))


class TwoLinkArm(FmuSlave):
    """Rigid two-link arm of Yang et al. (2022), eq. (40), with the true masses of Table 1."""

    model_description_text = ("Rigid two-link robot arm of Yang et al., Electronics 2022, eq. (40) and"
                              " Table 1, with the paper's disturbance d(t); RK4 inside each step")
    state_attributes = ("state",)

    def declare(self):
        self.input("tau", [0.0, 0.0], "Torque", "Drive torque on joint {i} from the controller")
        self.input("tau_ext", [0.0, 0.0], "Torque", "Extra external torque on joint {i} (added to tau)")
        self.output("q", [1.0, 0.5], "Angle", ["Joint 1 angle, measured from the horizontal",
                                               "Joint 2 angle, measured relative to link 1"])
        self.output("dq", [0.0, 0.0], "AngularVelocity", "Joint {i} angular velocity")
        self.output("ddq", [0.0, 0.0], "AngularAcceleration",
                    "Joint {i} angular acceleration at the end of the step, under the torque held over it")
        declare_arm_parameters(self, TRUE_ARM, "true plant")
        self.parameter("q_start", [1.0, 0.5], "Angle", "Initial angle of joint {i}")
        self.parameter("dq_start", [0.0, 0.0], "AngularVelocity", "Initial angular velocity of joint {i}")
        self.boolean_parameter("disturbance", True,
                               "Apply the paper's disturbance d1 = 2 sin t + 0.5 sin(200 pi t),"
                               " d2 = cos 2t + 0.5 sin(200 pi t) [N.m]")
        self.parameter("max_internal_step", 5e-4, "Time",
                       "Longest RK4 sub-step inside a communication step", valid=positive())
        self.state = [1.0, 0.5, 0.0, 0.0]

    def _applied_torque(self):
        tau1, tau2 = self.vector("tau")
        ext1, ext2 = self.vector("tau_ext")
        return tau1 + ext1, tau2 + ext2

    def _publish(self, t):
        q1, q2, dq1, dq2 = self.state
        tau1, tau2 = self._applied_torque()
        if self.disturbance_on:
            d1, d2 = paper_disturbance(t)
            tau1, tau2 = tau1 + d1, tau2 + d2
        self.set_vector("q", [q1, q2])
        self.set_vector("dq", [dq1, dq2])
        self.set_vector("ddq", list(joint_acceleration(q1, q2, dq1, dq2, tau1, tau2, self.arm)))

    def read_parameters(self):
        self.arm = read_arm_parameters(self)
        self.arm_constants = ArmConstants.of(self.arm)
        self.disturbance_on = self.value("disturbance")
        self.max_internal_step = self.value("max_internal_step")

    def compute_initial_outputs(self):
        self.state = self.vector("q_start") + self.vector("dq_start")
        self._publish(self.time)

    def step(self, t, h):
        n = substeps(h, self.max_internal_step)
        if n > MAX_SUBSTEPS:
            self.fail(f"fmi2DoStep: communicationStepSize = {h!r} needs {n} RK4 sub-steps of at most"
                      f" max_internal_step = {self.max_internal_step!r}; the limit is {MAX_SUBSTEPS}:"
                      " use a smaller communication step or a larger max_internal_step")
        state = integrate_held_torque(t, self.state, h, self._applied_torque(), self.arm_constants,
                                      self.disturbance_on, self.max_internal_step)
        if not all(x - x == 0.0 for x in state):  # NaN or inf
            self.fail(f"the arm state became non-finite at t = {t + h!r}: {state};"
                      " the torques or the step size are too large for this model")
        self.state = state
        self._publish(t + h)
