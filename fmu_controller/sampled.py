"""What every controller FMU shares: one interface for n joints (swap a controller by changing an FMU
file name) and the sampled-data timing, the law once per step and ``tau`` held (docs/mathematics.md
section 7).  The nominal model is the plant's: a :class:`NominalModel` the build sets."""
import math
from typing import Protocol

from fmu_common.slave import FmuSlave, positive
from fmu_common.traceable import subroutine


INPUTS = ("q_ref", "dq_ref", "ddq_ref", "q", "dq")
#: saturation limit [N m or N] where nothing better is known (the two-link arm; a URDF joint without
#: an effort limit)
DEFAULT_TAU_MAX = 1000.0


class NominalModel(Protocol):
    """The model ``M0, C0, G0`` a controller is written on, supplied by the plant it is built for."""

    #: the number of joints
    n_joints: int
    #: what the controller is for, in its model description ("for a two-link arm")
    built_for: str
    #: the names of the parameters :meth:`declare` declares (the torque depends on them)
    parameters: tuple

    def declare(self, slave):
        """Declare the nominal model's parameters on ``slave``."""

    def read(self, slave):
        """The function ``terms(q, dq) -> (M0(q), C0(q, q') q' + G0(q))`` of the parameters set on ``slave``."""


class SampledController(FmuSlave):
    """Base of the controller FMUs: declares the interface; subclasses implement :meth:`law`, the
    build sets :attr:`nominal_model`."""

    #: the plant's :class:`NominalModel` (set where the controller is composed for a plant)
    nominal_model = None
    #: the model description's text, with ``{built_for}`` where the nominal model's ``built_for`` goes
    model_description_template = ""
    #: the law's parameters that the torque depends on (its initial dependencies, with every
    #: input, the nominal model and the saturation)
    torque_parameters = ()
    #: the law's parameters that the sliding variable S depends on ("name[{i}]": joint i's)
    surface_parameters = ()
    #: the inputs that S_i depends on (joint i's errors)
    surface_inputs = ("q[{i}]", "dq[{i}]", "q_ref[{i}]", "dq_ref[{i}]")

    @property
    def n_joints(self):
        """The number of joints (the nominal model's)."""
        return self.nominal_model.n_joints

    def declare(self):
        self.model_description_text = self.model_description_template.format(built_for=self.nominal_model.built_for)
        self.declare_interface()
        self.declare_law()
        self.nominal_model.declare(self)
        self.boolean_parameter("limit_torque", False,
                               "Saturate each torque at +-tau_max (off by default, as in the paper)")
        self.declare_torque_limits()
        # The initial outputs are the law evaluated on the inputs present in initialisation:
        # tau on every input, S_i on joint i's errors only.
        self.set_initial_dependencies("tau", INPUTS + tuple(self.torque_parameters)
                                      + tuple(self.nominal_model.parameters) + ("limit_torque", "tau_max"))
        self.set_initial_dependencies("S", tuple(self.surface_inputs) + tuple(self.surface_parameters))

    def declare_interface(self):
        """Declare the inputs (reference, measured state) and outputs (tau, S), one per joint."""
        zeros = [0.0] * self.n_joints
        self.input("q_ref", zeros, "Angle", "Reference angle of joint {i}")
        self.input("dq_ref", zeros, "AngularVelocity", "Reference angular velocity of joint {i}")
        self.input("ddq_ref", zeros, "AngularAcceleration", "Reference angular acceleration of joint {i}")
        self.input("q", zeros, "Angle", "Measured angle of joint {i}")
        self.input("dq", zeros, "AngularVelocity", "Measured angular velocity of joint {i}")
        self.output("tau", zeros, "Torque",
                    "Commanded torque on joint {i}, held over the communication step", variability="discrete")
        self.output("S", zeros, "Angle", "Sliding variable S_{i} at the last sample", variability="discrete")

    def declare_torque_limits(self):
        """Declare ``tau_max``, the saturation limit (one for every joint)."""
        self.parameter("tau_max", DEFAULT_TAU_MAX, "Torque", "Torque limit of each joint when limit_torque is on",
                       valid=positive())

    def read_torque_limits(self):
        """The saturation limit of each joint."""
        return [self.value("tau_max")] * self.n_joints

    def declare_law(self):
        """Declare the law's own outputs and parameters."""
        raise NotImplementedError

    def read_parameters(self):
        # (q, dq) -> (M0(q), C0(q, q') q' + G0(q)): what every law is written on
        self.nominal_terms = self.nominal_model.read(self)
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
        try:    # the law: one C function of the native FMU, called by its init and its step
            tau, S, extra = subroutine(self.law)(self.vector("q"), self.vector("dq"), self.vector("q_ref"),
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
