"""Test-only FMU whose constructor raises (pythonfmu reports it, unescaped, as fmi2Fatal)."""
from fmu_common.slave import FmuSlave


class BadInit(FmuSlave):
    model_description_text = "Test model: a constructor that raises"

    def declare(self):
        self.input("u", 0.0, "Gain", "An input")
        self.output("y", 0.0, "Gain", "An output", initial_dependencies=())

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if kwargs.get("instance_name") != "dummyInstance":   # not while the FMU is built
            raise RuntimeError("cannot open %s: 100%s done %s%s%s%s%s%s")
