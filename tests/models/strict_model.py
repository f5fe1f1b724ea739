"""Test-only FMU whose parameter check refuses anything that is not a Python float: traced (the native
build), every run of its initialisation raises."""
from fmu_common.slave import FmuSlave


class Strict(FmuSlave):
    model_description_text = "Test model: a type check of a parameter"

    def declare(self):
        self.parameter("k", 2.0, "Gain", "A gain")
        self.input("u", 0.0, "Gain", "An input")
        self.output("y", 0.0, "Gain", "An output")

    def read_parameters(self):
        k = self.value("k")
        if not isinstance(k, float):
            raise TypeError(f"k must be a float, got {type(k).__name__}")
        self.k = k

    def compute_initial_outputs(self):
        self.set_vector("y", [self.k * self.value("u")])

    def step(self, t, h):
        self.compute_initial_outputs()
