"""Driving one FMU through fmpy's FMU2Slave in the tests, with its log and raw status codes."""
import ctypes
import tempfile

from fmpy.fmi1 import FMICallException

from cosim.fmi import Component
from cosim.system import ComponentDescription

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


class Instance:
    """An instantiated FMU; ``status(call, ...)`` returns the fmi2Status instead of raising."""

    def __init__(self, path, name="instance", start_time=0.0, setup=True):
        self._workdir = tempfile.TemporaryDirectory()
        self.component = Component(ComponentDescription(name, path), self._workdir.name)
        self.component.instantiate()
        if setup:   # setup=False: an instance in the error state from fmi2Instantiate on can be driven
            self.component.fmu.setupExperiment(startTime=start_time)
        self.fmu = self.component.fmu
        self.vr = {v.name: v.valueReference for v in self.component.description.modelVariables}
        self.messages = self.component.messages

    def status(self, function, *args):
        try:
            result = getattr(self.fmu, function)(self.fmu.component, *args)
            return int(result) if result is not None else OK
        except FMICallException as exc:
            return exc.status

    def set_real(self, values):
        names = list(values)
        n = len(names)
        return self.status("fmi2SetReal", (ctypes.c_uint32 * n)(*[self.vr[k] for k in names]), n,
                           (ctypes.c_double * n)(*[values[k] for k in names]))

    def get_real(self, names):
        n = len(names)
        out = (ctypes.c_double * n)()
        status = self.status("fmi2GetReal", (ctypes.c_uint32 * n)(*[self.vr[k] for k in names]), n, out)
        return status, list(out)

    def set_integer(self, values):
        names = list(values)
        n = len(names)
        return self.status("fmi2SetInteger", (ctypes.c_uint32 * n)(*[self.vr[k] for k in names]), n,
                           (ctypes.c_int * n)(*[values[k] for k in names]))

    def set_boolean(self, values):
        names = list(values)
        n = len(names)
        return self.status("fmi2SetBoolean", (ctypes.c_uint32 * n)(*[self.vr[k] for k in names]), n,
                           (ctypes.c_int * n)(*[int(bool(values[k])) for k in names]))

    def initialize(self, reals=None, integers=None, booleans=None):
        """Enter initialisation, set values, exit; return the status of fmi2ExitInitializationMode."""
        assert self.status("fmi2EnterInitializationMode") == OK
        if reals:
            assert self.set_real(reals) == OK
        if integers:
            assert self.set_integer(integers) == OK
        if booleans:
            assert self.set_boolean(booleans) == OK
        return self.status("fmi2ExitInitializationMode")

    def do_step(self, t, h):
        return self.status("fmi2DoStep", t, h, 1)

    def get_state(self):
        state = ctypes.c_void_p()
        assert self.status("fmi2GetFMUstate", ctypes.byref(state)) == OK
        return state

    def serialize(self, state):
        """The bytes of ``state`` (fmi2SerializedFMUstateSize, fmi2SerializeFMUstate)."""
        size = ctypes.c_size_t()
        assert self.status("fmi2SerializedFMUstateSize", state, ctypes.byref(size)) == OK
        buffer = (ctypes.c_char * size.value)()
        assert self.status("fmi2SerializeFMUstate", state, buffer, size) == OK
        return bytes(buffer)

    def deserialize(self, blob):
        """The FMU state of the bytes ``blob`` (fmi2DeSerializeFMUstate)."""
        state = ctypes.c_void_p()
        buffer = (ctypes.c_char * len(blob)).from_buffer_copy(blob)
        assert self.status("fmi2DeSerializeFMUstate", buffer, len(blob), ctypes.byref(state)) == OK
        return state

    def errors(self):
        return [text for level, text in self.messages if level == "Error"]

    def free(self):
        self.fmu.freeInstance()
        self.fmu = None
        self._workdir.cleanup()
