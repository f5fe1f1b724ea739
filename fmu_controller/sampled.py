"""What every controller FMU shares: one interface (swap a controller by changing an FMU file name) and
the sampled-data timing, the law once per step and ``tau`` held (docs/mathematics.md section 7)."""
import math

from fmu_common.slave import FmuSlave, positive
from fmu_plant.two_link_arm.dynamics import NOMINAL_ARM, ArmParameters, mass_matrix_and_bias
from fmu_plant.two_link_arm.parameters import declare_arm_parameters, read_arm_constants


INPUTS = ("q_ref", "dq_ref", "ddq_ref", "q", "dq")
#: saturation limit [N m or N] where nothing better is known (the two-link arm; a URDF joint without
#: an effort limit)
DEFAULT_TAU_MAX = 1000.0


class SampledController(FmuSlave):
    """Base of the controller FMUs: declares the interface; subclasses implement :meth:`law`."""

    #: number of joints (the two-link arm's; a robot controller sets its own)
    n_joints = 2
    #: the law's parameters that the torque depends on (its initial dependencies, with every
    #: input, the nominal model and the saturation)
    torque_parameters = ()
    #: the law's parameters that the sliding variable S depends on ("name[{i}]": joint i's)
    surface_parameters = ()
    #: the inputs that S_i depends on (joint i's errors)
    surface_inputs = ("q[{i}]", "dq[{i}]", "q_ref[{i}]", "dq_ref[{i}]")
    #: the parameters of the nominal model (the torque depends on them)
    nominal_parameters = ArmParameters._fields

    def declare(self):
        self.declare_interface()
        self.declare_law()
        self.declare_nominal_model()
        self.boolean_parameter("limit_torque", False,
                               "Saturate each torque at +-tau_max (off by default, as in the paper)")
        self.declare_torque_limits()
        # The initial outputs are the law evaluated on the inputs present in initialisation:
        # tau on every input, S_i on joint i's errors only.
        self.set_initial_dependencies("tau", INPUTS + tuple(self.torque_parameters) + tuple(self.nominal_parameters)
                                      + ("limit_torque", "tau_max"))
        self.set_initial_dependencies("S", tuple(self.surface_inputs) + tuple(self.surface_parameters))

    def declare_interface(self):
        """Declare the inputs (reference, measured state) and outputs (tau, S) of the two-link arm."""
        self.input("q_ref", [0.0, 0.0], "Angle", "Reference angle of joint {i}")
        self.input("dq_ref", [0.0, 0.0], "AngularVelocity", "Reference angular velocity of joint {i}")
        self.input("ddq_ref", [0.0, 0.0], "AngularAcceleration", "Reference angular acceleration of joint {i}")
        self.input("q", [0.0, 0.0], "Angle", "Measured angle of joint {i}")
        self.input("dq", [0.0, 0.0], "AngularVelocity", "Measured angular velocity of joint {i}")
        self.output("tau", [0.0, 0.0], "Torque",
                    "Commanded torque on joint {i}, held over the communication step", variability="discrete")
        self.output("S", [0.0, 0.0], "Angle", "Sliding variable S_{i} at the last sample", variability="discrete")

    def declare_torque_limits(self):
        """Declare ``tau_max``, the saturation limit (one for both joints of the two-link arm)."""
        self.parameter("tau_max", DEFAULT_TAU_MAX, "Torque", "Torque limit of each joint when limit_torque is on",
                       valid=positive())

    def read_torque_limits(self):
        """The saturation limit of each joint."""
        return [self.value("tau_max")] * self.n_joints

    def declare_nominal_model(self):
        """Declare the parameters of the nominal model M0, C0, G0 (the two-link arm's)."""
        declare_arm_parameters(self, NOMINAL_ARM, "nominal model M0, C0, G0 of the controller")

    def read_nominal_model(self):
        """The nominal model the law gets (the two-link arm's parameter groups)."""
        return read_arm_constants(self)

    def nominal_terms(self, q, dq):
        """``(M0(q), C0(q, q') q' + G0(q))`` of the nominal model: what every law is written on."""
        return mass_matrix_and_bias(q, dq, self.nominal)

    def declare_law(self):
        """Declare the law's own outputs and parameters."""
        raise NotImplementedError

    def read_parameters(self):
        self.nominal = self.read_nominal_model()
        self.tau_limit = self.read_torque_limits() if self.value("limit_torque") else None
        self.read_law_parameters()

    def read_law_parameters(self):
        """Cache the law's parameters."""

    def law(self, q, dq, q_ref, dq_ref, ddq_ref):
        """Return ``(tau, S, extra)`` for the inputs at the sample; ``extra`` goes to :meth:`advance`."""
        raise NotImplementedError

    def advance(self, extra, h, saturated):
        """Integrate the law's internal state over the step (default: none); ``saturated``
        tells whether a torque was limited at this sample."""

    def _evaluate(self):
        try:
            tau, S, extra = self.law(self.vector("q"), self.vector("dq"), self.vector("q_ref"),
                                     self.vector("dq_ref"), self.vector("ddq_ref"))
        except OverflowError:    # a power of a number too large: as a torque that is not finite
            tau = [math.inf] * self.n_joints
        if not all(x - x == 0.0 for x in tau):   # NaN or inf: the law cannot go on (the loop diverged)
            self.fail(f"the torque is not finite at t = {self.time!r}: tau = {list(tau)} from q = {self.vector('q')},"
                      f" dq = {self.vector('dq')}; the loop diverged, or the gains are too large for this arm")
        saturated = False
        if self.tau_limit is not None:
            limited = [min(max(x, -limit), limit) for x, limit in zip(tau, self.tau_limit)]
            saturated = limited != tau
            tau = limited
        self.set_vector("tau", tau)
        self.set_vector("S", S)
        return extra, saturated

    def compute_initial_outputs(self):
        self._evaluate()

    def step(self, t, h):
        extra, saturated = self._evaluate()
        self.advance(extra, h, saturated)
