"""The tests' own model with a scalar state (not a list) and a loop in read_parameters(): y = the
integral of gain**k * u, k = ceil(min(|gain|, 4)) (at least 1)."""
import math

from fmu_common.slave import FmuSlave
from fmu_common.traceable import repeat


class Accumulator(FmuSlave):
    """y' = gain**k * u from y(0) = 0, the integral kept in a float."""

    model_description_text = "Test model of the toolchain: an integrator with a scalar state"
    state_attributes = ("total",)

    def declare(self):
        self.parameter("gain", 2.0, "Gain", "Gain of the integrand, applied ceil(min(|gain|, 4)) times")
        self.input("u", 0.0, "Gain", "Integrand")
        self.output("y", 0.0, "Gain", "The integral of gain**k * u")
        self.total = 0.0

    def read_parameters(self):   # a loop (its count traced) before read_parameters() returns
        gain = self.value("gain")
        times = max(1, math.ceil(min(abs(gain), 4.0)))
        self.factor = repeat(times, lambda i, a: (a * gain,), (1.0,))[0]

    def compute_initial_outputs(self):
        self.total = 0.0
        self.set_vector("y", [self.total])

    def step(self, t, h):
        self.total = self.total + self.factor * self.value("u") * h
        self.set_vector("y", [self.total])
