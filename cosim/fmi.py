"""FMI 2.0 co-simulation instances on fmpy, with their messages, and the buffers the master moves values in.

The hot path calls the FMUs' C functions (as fmpy loaded them) directly into buffers allocated once.
"""
import ctypes
import itertools
import tempfile

import numpy as np
from fmpy import calloc, extract, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2StepFinishedTYPE)
from fmpy.logging import addLoggerProxy

from cosim.system import ComponentDescription, SystemDescriptionError, enumeration_value

STATUS_NAMES = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}

_LOG_SINKS = {}
_LOG_KEYS = itertools.count(1)


def _dispatch_log(env, instance, status, category, message):
    text = (message or b"").decode("utf-8", "replace")
    sink = _LOG_SINKS.get(env)
    if sink is None:  # an FMU instantiated elsewhere in this process (e.g. by fmpy itself)
        print(f"[{STATUS_NAMES.get(status, status)}] {text}")
    else:
        sink.append((STATUS_NAMES.get(status, str(status)), text))


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)


def check(status, function):
    """Raise fmpy's FMICallException for a status worse than fmi2Warning."""
    if status > 1:
        raise FMICallException(function=function, status=status)


class Component(ComponentDescription):
    """One FMU, unpacked into ``workdir`` and instantiated, with its message log ``messages``."""

    def __init__(self, description, workdir):
        self.__dict__.update(description.__dict__)
        self.unzip_dir = extract(self.path, unzipdir=tempfile.mkdtemp(dir=workdir))
        self.messages = []
        self.fmu = None
        self._log_key = None

    def instantiate(self):
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzip_dir,
                             modelIdentifier=self.description.coSimulation.modelIdentifier,
                             instanceName=self.name)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _LOGGER
        callbacks.allocateMemory = _ALLOCATE
        callbacks.freeMemory = _FREE
        callbacks.stepFinished = fmi2StepFinishedTYPE()
        self._log_key = next(_LOG_KEYS)
        _LOG_SINKS[self._log_key] = self.messages
        callbacks.componentEnvironment = self._log_key
        # fmpy's native proxy formats the printf-style message; it keeps one Python logger
        # for the whole process, so messages are dispatched by componentEnvironment.
        addLoggerProxy(ctypes.byref(callbacks))
        self._callbacks = callbacks  # keep the ctypes structure alive
        self.fmu.instantiate(callbacks=callbacks, loggingOn=False)
        # the C functions of the library fmpy loaded, with the ctypes prototypes it set on them
        # (ctypes caches a library's functions by name); fmpy's checking wrappers are skipped
        self.get_real = self.fmu.dll.fmi2GetReal
        self.set_real = self.fmu.dll.fmi2SetReal
        self.do_step = self.fmu.dll.fmi2DoStep
        if not self.do_step.argtypes:    # an fmpy that loads its functions differently
            raise RuntimeError("fmpy did not set the ctypes prototype of fmi2DoStep on FMU2Slave.dll")

    def free(self):
        """Free the instance (never raises: freeing after a failed call must not hide the failure)."""
        if self.fmu is not None:
            try:
                self.fmu.freeInstance()
            except Exception:
                pass
            self.fmu = None
        _LOG_SINKS.pop(self._log_key, None)

    def set_value(self, name, value):
        """Set a parameter or input by name (values already checked by :func:`cosim.system.check_parameters`)."""
        variable = self.variable(name)
        vr = [variable.valueReference]
        if variable.type == "Real":
            self.fmu.setReal(vr, [float(value)])
        elif variable.type == "Boolean":
            self.fmu.setBoolean(vr, [bool(value)])
        elif variable.type in ("Integer", "Enumeration"):
            self.fmu.setInteger(vr, [enumeration_value(variable, value) if variable.type == "Enumeration"
                                     else int(value)])
        else:
            raise SystemDescriptionError(f"{self.name}.{name}: variables of type {variable.type} cannot be set")


class Transfer:
    """Values moved from one source component to one target component in one call pair."""

    def __init__(self, source, target, source_vrs, target_vrs):
        n = len(source_vrs)
        self.source, self.target, self.n = source, target, n
        self.source_vrs = (ctypes.c_uint32 * n)(*source_vrs)
        self.target_vrs = (ctypes.c_uint32 * n)(*target_vrs)
        self.values = (ctypes.c_double * n)()

    def fetch(self):
        check(self.source.get_real(self.source.fmu.component, self.source_vrs, self.n, self.values), "fmi2GetReal")

    def deliver(self):
        check(self.target.set_real(self.target.fmu.component, self.target_vrs, self.n, self.values), "fmi2SetReal")


class Recorder:
    """The recorded Real variables of one component and their columns in the results."""

    def __init__(self, component, vrs, columns):
        n = len(vrs)
        self.component, self.n, self.column_list = component, n, list(columns)
        contiguous = list(columns) == list(range(columns[0], columns[0] + n))
        self.columns = slice(columns[0], columns[0] + n) if contiguous else np.array(columns)
        self.vrs = (ctypes.c_uint32 * n)(*vrs)
        self.values = (ctypes.c_double * n)()
        self.view = np.ctypeslib.as_array(self.values)

    def record(self, row):
        status = self.get_real(self.pointer, self.vrs, self.n, self.values)
        if status > 1:
            raise FMICallException(function="fmi2GetReal", status=status)
        row[self.columns] = self.view

    def bind(self):
        """Take the instance's function and pointer (after it is instantiated)."""
        self.get_real, self.pointer = self.component.get_real, self.component.fmu.component
