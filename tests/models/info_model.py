"""Test-only FMU that logs information (status OK) from its traced step, and a warning: the native FMU must
filter them by fmi2SetDebugLogging's switch and categories as the Python FMU does."""
from pythonfmu.enums import Fmi2Status

from fmu_common.slave import FmuSlave


class Informer(FmuSlave):
    """y = 2 u; logs u at each step (status OK) and a warning when u < 0."""

    model_description_text = "Test model: logs information from its step"

    def declare(self):
        self.input("u", 0.0, "Gain", "The input")
        self.output("y", 0.0, "Gain", "The output", variability="discrete", initial_dependencies=())

    def step(self, t, h):
        u = self.value("u")
        self.log(f"u = {u!r} at t = {t!r}")
        if u < 0.0:
            self.log(f"u = {u!r} is negative", Fmi2Status.warning)
        self.set_vector("y", [2.0 * u])
