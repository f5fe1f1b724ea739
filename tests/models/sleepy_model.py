"""Test-only FMU whose step can block with the GIL released, waiting for the host (a Python host:
the model runs in its interpreter)."""
import sys

from fmu_common.slave import FmuSlave


class Sleepy(FmuSlave):
    """One input, one output; with u > 0.5 its step waits up to 5 s for the host's __main__.EVENT."""

    model_description_text = "Test model: a step that waits for the host with the GIL released"

    def declare(self):
        self.input("u", 0.0, "Gain", "An input")
        self.output("y", 0.0, "Gain", "An output", initial_dependencies=())

    def step(self, t, h):
        if self.value("u") > 0.5:
            sys.modules["__main__"].EVENT.wait(5.0)
        self.set_vector("y", [t + h])
