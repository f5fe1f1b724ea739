"""The tests' own model with subroutines (fmu_common.traceable.subroutine): an oscillator
x'' = -k x - 0.1 k x^3 - c x' + u by RK4 sub-steps in a repeat(), whose acceleration (with a check inside
it and the spring, another subroutine, inside that) is called at the four stages and in the
initialisation, and a limiter whose fork goes on both ways."""
import math

from fmu_common.slave import FmuSlave
from fmu_common.traceable import repeat, subroutine


class NotFinite(ValueError):
    """The spring's force is not a number; ``pulling``: whether it is below 0."""

    def __init__(self, message, pulling):
        super().__init__(message)
        self.pulling = pulling


@subroutine
def spring(x, k):
    """The hardening spring's force and potential energy."""
    return -k * x - 0.1 * k * x * x * x, 0.5 * k * x * x + 0.025 * k * x * x * x * x


@subroutine
def acceleration(x, v, u, k, c, half_m):
    """x'' at (x, x') (unit mass), and the energy with mass 2 ``half_m`` (which the model does not use: not in
    the C, nor what only it reads)."""
    force, potential = spring(x, k)
    pulling = force < 0.0
    if not force - force == 0.0:
        raise NotFinite(f"the spring's force {force!r} at x = {x!r} is not finite", pulling)
    return force - c * v + u, potential + half_m * v * v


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
        self.parameter("max_step", 1e-3, "Gain", "Longest RK4 sub-step")
        self.parameter("m", 1.0, "Gain", "Mass of the energy (read by nothing else)")
        self.input("u", 0.0, "Gain", "Force")
        self.output("x", 0.0, "Gain", "Position")
        self.output("v", 0.0, "Gain", "Velocity")
        self.output("a", 0.0, "Gain", "Acceleration at the start of the last step")
        self.state = [0.5, 0.0]

    def _acceleration(self, x, v):
        return acceleration(x, v, self.value("u"), self.value("k"), self.value("c"), 0.5 * self.value("m"))[0]

    def compute_initial_outputs(self):
        self.state = [self.value("x0"), self.value("v0")]
        self.set_vector("x", [self.state[0]])
        self.set_vector("v", [self.state[1]])
        self.set_vector("a", [self._acceleration(*self.state)])

    def step(self, t, h):
        steps = max(1, math.ceil(h / self.value("max_step")))
        s = h / steps

        def substep(_, x, v, a):
            try:
                a1 = self._acceleration(x, v)
                a2 = self._acceleration(x + 0.5 * s * v, v + 0.5 * s * a1)
                a3 = self._acceleration(x + 0.5 * s * (v + 0.5 * s * a1), v + 0.5 * s * a2)
                a4 = self._acceleration(x + s * (v + 0.5 * s * a2), v + s * a3)
            except NotFinite as exc:    # a fork on a value computed in the call before its check
                self.fail(f"at t = {t!r}: {exc}; the spring {'pulls' if exc.pulling else 'pushes'}")
            v2, v3, v4 = v + 0.5 * s * a1, v + 0.5 * s * a2, v + s * a3
            return (x + s / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4), v + s / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
                    a1)
        x, v, a = repeat(steps, substep, (*self.state, 0.0))
        self.state = [limited(x, self.value("limit")), v]
        self.set_vector("x", [self.state[0]])
        self.set_vector("v", [v])
        self.set_vector("a", [a])
