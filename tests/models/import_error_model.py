"""Test-only FMU whose module raises when imported -- at run time only: when a file
``raise_at_import`` lies beside it (a test puts it into the extracted FMU), so that it builds."""
from pathlib import Path

from fmu_common.slave import FmuSlave

if (Path(__file__).resolve().parent / "raise_at_import").exists():
    raise RuntimeError("this model refuses to be imported")


class ImportError_(FmuSlave):
    """One output."""

    model_description_text = "Test model: raises at import when told to"

    def declare(self):
        self.output("y", 0.0, "Gain", "An output", initial_dependencies=())

    def step(self, t, h):
        self.set_vector("y", [1.0])
