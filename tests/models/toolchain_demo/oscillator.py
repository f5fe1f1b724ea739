"""The tests' own model with subroutines (fmu_common.traceable.subroutine): an oscillator
x'' = -k x - 0.1 k x^3 - c x' + u by RK4, whose acceleration (with a check inside it and the spring's
force, another subroutine, inside that) is called at the four stages and in the initialisation, and a
limiter whose fork goes on both ways."""
from fmu_common.slave import FmuSlave
from fmu_common.traceable import subroutine


class NotFinite(ValueError):
    """The oscillator's position is not a number."""


@subroutine
def spring_force(x, k):
    """The hardening spring's force."""
    return -k * x - 0.1 * k * x * x * x


@subroutine
def acceleration(x, v, u, k, c):
    """x'' at (x, x')."""
    if not x - x == 0.0:
        raise NotFinite(f"the position {x!r} is not finite")
    return spring_force(x, k) - c * v + u


@subroutine
def limited(x, limit):
    """x within +-limit."""
    if x > limit:
        return limit
    if x < -limit:
        return -limit
    return x


class Oscillator(FmuSlave):
    """A forced nonlinear oscillator, its position limited after each step."""

    model_description_text = "Test model of the toolchain: an oscillator with subroutines"
    state_attributes = ("state",)

    def declare(self):
        self.parameter("k", 3.0, "Gain", "Stiffness")
        self.parameter("c", 0.2, "Gain", "Damping")
        self.parameter("limit", 2.0, "Gain", "Limit of the position")
        self.parameter("x0", 0.5, "Gain", "Initial position")
        self.parameter("v0", 0.0, "Gain", "Initial velocity")
        self.input("u", 0.0, "Gain", "Force")
        self.output("x", 0.0, "Gain", "Position")
        self.output("v", 0.0, "Gain", "Velocity")
        self.output("a", 0.0, "Gain", "Acceleration at the start of the last step")
        self.state = [0.5, 0.0]

    def _acceleration(self, x, v):
        return acceleration(x, v, self.value("u"), self.value("k"), self.value("c"))

    def compute_initial_outputs(self):
        self.state = [self.value("x0"), self.value("v0")]
        self.set_vector("x", [self.state[0]])
        self.set_vector("v", [self.state[1]])
        self.set_vector("a", [self._acceleration(*self.state)])

    def step(self, t, h):
        x, v = self.state
        try:
            a1 = self._acceleration(x, v)
            a2 = self._acceleration(x + 0.5 * h * v, v + 0.5 * h * a1)
            a3 = self._acceleration(x + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2)
            a4 = self._acceleration(x + h * (v + 0.5 * h * a2), v + h * a3)
        except NotFinite as exc:
            self.fail(f"at t = {t!r}: {exc}")
        v2, v3, v4 = v + 0.5 * h * a1, v + 0.5 * h * a2, v + h * a3
        x = x + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        self.state = [limited(x, self.value("limit")), v]
        self.set_vector("x", [self.state[0]])
        self.set_vector("v", [v])
        self.set_vector("a", [a1])
