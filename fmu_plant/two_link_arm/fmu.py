"""``TwoLinkArm.fmu``: the arm of eq. (40) as an FMI 2.0 co-simulation slave.

Each ``fmi2DoStep(t, h)`` holds ``tau + tau_ext`` and integrates with equal RK4 sub-steps no
longer than ``max_internal_step``, the disturbance d(t) (100 Hz) evaluated inside them; the
default 0.5 ms keeps q within 1e-8 rad of solve_ivp over 10 s (docs/fmus.md).
"""
from fmu_common.slave import FmuSlave, positive
from fmu_plant.substeps import checked_substeps
from fmu_plant.two_link_arm.dynamics import INITIAL_ANGLES, INITIAL_RATES, TRUE_ARM, ArmParameters, acceleration
from fmu_plant.two_link_arm.integration import integrate_held_torque
from fmu_plant.two_link_arm.parameters import declare_arm_parameters, read_arm_constants


class TwoLinkArm(FmuSlave):
    """Rigid two-link arm of Yang et al. (2022), eq. (40), with the true masses of Table 1."""

    model_description_text = ("Rigid two-link robot arm of Yang et al., Electronics 2022, eq. (40) and"
                              " Table 1, with the paper's disturbance d(t); RK4 inside each step")
    state_attributes = ("state",)

    def declare(self):
        self.input("tau", [0.0, 0.0], "Torque", "Drive torque on joint {i} from the controller")
        self.input("tau_ext", [0.0, 0.0], "Torque", "Extra external torque on joint {i} (added to tau)")
        self.output("q", list(INITIAL_ANGLES), "Angle", ["Joint 1 angle, measured from the horizontal",
                                                         "Joint 2 angle, measured relative to link 1"])
        self.output("dq", list(INITIAL_RATES), "AngularVelocity", "Joint {i} angular velocity")
        self.output("ddq", [0.0, 0.0], "AngularAcceleration",
                    "Joint {i} angular acceleration at the end of the step, under the torque held over it")
        declare_arm_parameters(self, TRUE_ARM, "true plant")
        self.parameter("q_start", list(INITIAL_ANGLES), "Angle", "Initial angle of joint {i}")
        self.parameter("dq_start", list(INITIAL_RATES), "AngularVelocity", "Initial angular velocity of joint {i}")
        self.boolean_parameter("disturbance", True,
                               "Apply the paper's disturbance d1 = 2 sin t + 0.5 sin(200 pi t),"
                               " d2 = cos 2t + 0.5 sin(200 pi t) [N.m]")
        self.parameter("max_internal_step", 5e-4, "Time",
                       "Longest RK4 sub-step inside a communication step", valid=positive())
        # After initialisation q and dq are the initial state (no input enters them: no
        # algebraic loop through a controller in initialisation); ddq is the acceleration
        # under the torque inputs present then.
        self.set_initial_dependencies("q", ("q_start[{i}]",))
        self.set_initial_dependencies("dq", ("dq_start[{i}]",))
        self.set_initial_dependencies("ddq", ("tau", "tau_ext", "q_start", "dq_start") + ArmParameters._fields
                                      + ("disturbance",))
        self.state = [*INITIAL_ANGLES, *INITIAL_RATES]

    def _applied_torque(self):
        tau1, tau2 = self.vector("tau")
        ext1, ext2 = self.vector("tau_ext")
        return tau1 + ext1, tau2 + ext2

    def _publish(self, t):
        q1, q2, dq1, dq2 = self.state
        tau1, tau2 = self._applied_torque()
        self.set_vector("q", [q1, q2])
        self.set_vector("dq", [dq1, dq2])
        self.set_vector("ddq", list(acceleration(t, q1, q2, dq1, dq2, tau1, tau2, self.arm, self.disturbance_on)))

    def read_parameters(self):
        self.arm = read_arm_constants(self)
        self.disturbance_on = self.value("disturbance")
        self.max_internal_step = self.value("max_internal_step")

    def compute_initial_outputs(self):
        self.state = self.vector("q_start") + self.vector("dq_start")
        self._publish(self.time)

    def step(self, t, h):
        checked_substeps(self, h, self.max_internal_step)
        state = integrate_held_torque(t, self.state, h, self._applied_torque(), self.arm,
                                      self.disturbance_on, self.max_internal_step)
        if not all(x - x == 0.0 for x in state):  # NaN or inf
            self.fail(f"the arm state became non-finite at t = {t + h!r}: {state};"
                      " the torques or the step size are too large for this model")
        self.state = state
        self._publish(t + h)
