"""Test-only FMU whose module imports a standard-library module no project model imports (wave),
so that its runtime carries a module another FMU's runtime lacks."""
import wave

from fmu_common.slave import FmuSlave


class WaveModel(FmuSlave):
    """One output: the number of channels of a mono wave file's parameters, 1."""

    model_description_text = "Test model: imports the wave module"

    def declare(self):
        self.output("y", 0.0, "Gain", "An output", initial_dependencies=())

    def step(self, t, h):
        self.set_vector("y", [float(wave._wave_params(1, 2, 8000, 0, "NONE", "not compressed").nchannels)])
