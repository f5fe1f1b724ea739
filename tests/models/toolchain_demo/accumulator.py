"""The tests' own model with a scalar state (not a list): y = the integral of gain * u."""
from fmu_common.slave import FmuSlave


class Accumulator(FmuSlave):
    """y' = gain * u from y(0) = 0, the integral kept in a float."""

    model_description_text = "Test model of the toolchain: an integrator with a scalar state"
    state_attributes = ("total",)

    def declare(self):
        self.parameter("gain", 2.0, "Gain", "Gain of the integrand")
        self.input("u", 0.0, "Gain", "Integrand")
        self.output("y", 0.0, "Gain", "The integral of gain * u")
        self.total = 0.0

    def compute_initial_outputs(self):
        self.total = 0.0
        self.set_vector("y", [self.total])

    def step(self, t, h):
        self.total = self.total + self.value("gain") * self.value("u") * h
        self.set_vector("y", [self.total])
