"""A fixed-step co-simulation master for FMI 2.0 co-simulation FMUs, on fmpy.

The master knows nothing about the models: a :class:`System` (components,
FMU files, connections, parameters, step order) is data.

Timing
------
After ``fmi2DoStep(t_k, h)`` an FMU's outputs belong to ``t_k + h``.

* Gauss-Seidel (default): in each macro step the components are stepped in
  ``System.order``; right before its ``doStep(t_k, h)`` each component's inputs
  are set from the *current* outputs of their sources.  A component stepped
  earlier in the same macro step has already advanced, so its outputs belong
  to ``t_k + h``; one stepped later still shows ``t_k``.  For a sampled
  controller with no computation delay the order is: controller (reads the
  arm's and the reference's outputs at ``t_k``, computes ``tau_k``), then arm
  (integrates ``[t_k, t_k + h]`` under ``tau_k``), then reference.
* Jacobi: all inputs are set from the outputs of the previous macro step,
  then every component steps; each connection then carries a value one step
  old wherever Gauss-Seidel would have used a fresh one (here: the arm gets
  ``tau_{k-1}``, a delay of one step in the loop).

Initialisation: all FMUs enter initialisation mode and get their parameters;
then, in ``order``, each gets its inputs from its sources' initial outputs
(read in initialisation mode) and leaves initialisation mode.

Recording: row 0 holds the outputs after initialisation at ``start_time``;
row k holds the outputs after the k-th macro step, at ``start_time + k h``.
An output that is held over a step (a sampled torque) therefore appears at
the end of the step it was applied over.
"""
import ctypes
import itertools
import math
import shutil
import tempfile
from dataclasses import dataclass, field

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.logging import addLoggerProxy
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackFreeMemoryTYPE, \
    fmi2CallbackAllocateMemoryTYPE, fmi2StepFinishedTYPE, fmi2True

GAUSS_SEIDEL, JACOBI = "gauss-seidel", "jacobi"
_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


class SystemDescriptionError(Exception):
    """A system description that cannot be simulated (checked before any FMU is instantiated).

    ``key`` names the offending part of the description (``"components.plant"``,
    ``"connections[3]"``, ``"parameters.controller.k1"``, ...), or is None.
    """

    def __init__(self, message, key=None):
        super().__init__(message)
        self.key = key


class CosimError(Exception):
    """An FMU call failed during the co-simulation; the message names the component and time."""


@dataclass
class System:
    """A co-simulation system as data.

    Parameters
    ----------
    components : dict
        Component name -> path of its FMU.
    connections : list of (str, str)
        ``("source.output", "target.input")`` pairs, names as in the FMUs.
    parameters : dict
        Component name -> {variable name: value}; enumerations accept item names.
    order : list of str
        Step order for Gauss-Seidel (default: the order of ``components``).
    record : list of str or None
        ``"component.variable"`` names of Real variables to record (default: all outputs).
    """

    components: dict
    connections: list = field(default_factory=list)
    parameters: dict = field(default_factory=dict)
    order: list = None
    record: list = None

    def step_order(self):
        return list(self.order) if self.order else list(self.components)


def split_name(qualified):
    """``"plant.q[1]"`` -> ``("plant", "q[1]")``."""
    component, dot, variable = qualified.partition(".")
    if not dot or not component or not variable:
        raise SystemDescriptionError(f"'{qualified}' is not of the form component.variable")
    return component, variable


def merge_parameters(*layers):
    """Merge {component: {name: value}} dicts, later layers winning."""
    merged = {}
    for layer in layers:
        for component, values in (layer or {}).items():
            merged.setdefault(component, {}).update(values)
    return merged


class _Description:
    """The model description of one component's FMU, read without extracting it."""

    def __init__(self, name, path, key=None):
        self.name = name
        self.path = str(path)
        try:
            self.description = read_model_description(self.path)
        except Exception as exc:
            raise SystemDescriptionError(f"component '{name}': cannot read FMU '{path}': {exc}",
                                         key or f"components.{name}") from None
        self.variables = {v.name: v for v in self.description.modelVariables}

    def variable(self, name, key=None):
        try:
            return self.variables[name]
        except KeyError:
            close = [v for v in self.variables if v.split("[")[0] == name.split("[")[0]]
            hint = f"; did you mean {', '.join(close)}?" if close else \
                f"; its variables are {', '.join(self.variables)}"
            raise SystemDescriptionError(f"component '{self.name}' ({self.path}) has no variable '{name}'{hint}",
                                         key) from None


class _Component(_Description):
    """One instantiated FMU with its variable table and message log."""

    def __init__(self, name, path, workdir):
        super().__init__(name, path)
        self.unzip_dir = extract(self.path, unzipdir=tempfile.mkdtemp(dir=workdir))
        self.messages = []
        self.fmu = None

    def instantiate(self):
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.unzip_dir,
                             modelIdentifier=self.description.coSimulation.modelIdentifier,
                             instanceName=self.name)

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _LOGGER
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_free)
        callbacks.stepFinished = fmi2StepFinishedTYPE()
        self._log_key = next(_LOG_KEYS)
        _LOG_SINKS[self._log_key] = self.messages
        callbacks.componentEnvironment = self._log_key
        # fmpy's native proxy formats the printf-style message; it keeps one Python logger
        # for the whole process, so messages are dispatched by componentEnvironment.
        addLoggerProxy(ctypes.byref(callbacks))
        self._callbacks = callbacks  # keep the ctypes structure alive
        self.fmu.instantiate(callbacks=callbacks, loggingOn=False)
        # the C functions with fmpy's ctypes prototypes, called without its Python wrapper
        self.get_real = self.fmu._functions["fmi2GetReal"]
        self.set_real = self.fmu._functions["fmi2SetReal"]
        self.do_step = self.fmu._functions["fmi2DoStep"]

    def set_value(self, name, value):
        variable = self.variable(name)
        vr = [variable.valueReference]
        if variable.type == "Real":
            self.fmu.setReal(vr, [float(value)])
        elif variable.type == "Boolean":
            self.fmu.setBoolean(vr, [bool(value)])
        elif variable.type in ("Integer", "Enumeration"):
            if isinstance(value, str):
                items = {item.name: int(item.value) for item in variable.declaredType.items}
                if value not in items:
                    raise SystemDescriptionError(f"{self.name}.{name} = '{value}' is not one of {', '.join(items)}")
                value = items[value]
            self.fmu.setInteger(vr, [int(value)])
        else:
            raise SystemDescriptionError(f"{self.name}.{name}: variables of type {variable.type} cannot be set")


_LOG_SINKS = {}
_LOG_KEYS = itertools.count(1)


def _dispatch_log(env, instance, status, category, message):
    text = (message or b"").decode("utf-8", "replace")
    sink = _LOG_SINKS.get(env)
    if sink is None:  # an FMU instantiated elsewhere in this process (e.g. by fmpy itself)
        print(f"[{_STATUS.get(status, status)}] {text}")
    else:
        sink.append((_STATUS.get(status, str(status)), text))


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)

_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


def _calloc(n, size):
    return _libc.calloc(n, size)


def _free(pointer):
    _libc.free(pointer)


def _check(status, function):
    if status > 1:  # worse than fmi2Warning
        raise FMICallException(function=function, status=status)


class _Transfer:
    """Values moved from one source component to one target component in one call pair.

    The hot path calls the FMU's C functions directly (fmpy's ctypes prototypes,
    without its Python wrapper) into buffers allocated once.
    """

    def __init__(self, source, target, source_vrs, target_vrs):
        n = len(source_vrs)
        self.source, self.target, self.n = source, target, n
        self.source_vrs = (ctypes.c_uint32 * n)(*source_vrs)
        self.target_vrs = (ctypes.c_uint32 * n)(*target_vrs)
        self.values = (ctypes.c_double * n)()

    def fetch(self):
        _check(self.source.get_real(self.source.fmu.component, self.source_vrs, self.n, self.values), "fmi2GetReal")

    def deliver(self):
        _check(self.target.set_real(self.target.fmu.component, self.target_vrs, self.n, self.values), "fmi2SetReal")


def _a(word):
    return f"a{'n' if word[0] in 'aeiou' else ''} {word}"


def check_system(system, parameters=None, descriptions=None):
    """Check ``system`` (and extra ``parameters``) against the FMUs' model descriptions.

    Nothing is instantiated.  Returns ``(descriptions, recorded names)``; raises
    :class:`SystemDescriptionError` naming the offending key.
    """
    if descriptions is None:
        descriptions = {name: _Description(name, path) for name, path in system.components.items()}
    components = descriptions
    order = system.step_order()
    if sorted(order) != sorted(components):
        raise SystemDescriptionError(f"order {order} must list each component once: {', '.join(components)}",
                                     "order")
    for index, connection in enumerate(system.connections):
        key = f"connections[{index}]"
        if len(connection) != 2:
            raise SystemDescriptionError(f"connection {connection!r} must be a pair [source, target]", key)
        source, target = connection
        try:
            (sc, sv), (tc, tv) = split_name(source), split_name(target)
        except SystemDescriptionError as exc:
            raise SystemDescriptionError(f"connection {source} -> {target}: {exc}", key) from None
        for component in (sc, tc):
            if component not in components:
                raise SystemDescriptionError(f"connection {source} -> {target}: unknown component '{component}';"
                                             f" components are {', '.join(components)}", key)
        s, t = components[sc].variable(sv, key), components[tc].variable(tv, key)
        if s.causality != "output":
            raise SystemDescriptionError(f"connection {source} -> {target}: {source} is {_a(s.causality)},"
                                         " not an output", key)
        if t.causality != "input":
            raise SystemDescriptionError(f"connection {source} -> {target}: {target} is {_a(t.causality)},"
                                         " not an input", key)
        if s.type != "Real" or t.type != "Real":
            raise SystemDescriptionError(f"connection {source} -> {target}: only Real variables can be connected",
                                         key)
        if (s.unit or "") != (t.unit or ""):
            raise SystemDescriptionError(f"connection {source} -> {target}: unit '{s.unit}' of {source} does not"
                                         f" match unit '{t.unit}' of {target}", key)
    targets = [connection[1] for connection in system.connections]
    duplicates = sorted({t for t in targets if targets.count(t) > 1})
    if duplicates:
        raise SystemDescriptionError(f"inputs connected more than once: {', '.join(duplicates)}", "connections")
    for component, values in merge_parameters(system.parameters, parameters).items():
        if component not in components:
            raise SystemDescriptionError(f"parameters for unknown component '{component}';"
                                         f" components are {', '.join(components)}", f"parameters.{component}")
        for name, value in values.items():
            key = f"parameters.{component}.{name}"
            variable = components[component].variable(name, key)
            if variable.causality not in ("parameter", "input"):
                raise SystemDescriptionError(f"{component}.{name} is {_a(variable.causality)};"
                                             " only parameters and inputs can be set", key)
            _check_value(component, name, variable, value, key)
    return descriptions, _record_names(system, components)


def _check_value(component, name, variable, value, key):
    if variable.type == "Real" and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise SystemDescriptionError(f"{component}.{name} = {value!r}: a number is needed", key)
    if variable.type == "Boolean" and not isinstance(value, bool):
        raise SystemDescriptionError(f"{component}.{name} = {value!r}: true or false is needed", key)
    if variable.type == "Enumeration":
        items = {item.name: int(item.value) for item in variable.declaredType.items}
        if isinstance(value, str) and value not in items:
            raise SystemDescriptionError(f"{component}.{name} = '{value}' is not one of {', '.join(items)}", key)


def _record_names(system, components):
    if system.record:
        names = list(system.record)
        for index, name in enumerate(names):
            key = f"record[{index}]"
            try:
                component, variable = split_name(name)
            except SystemDescriptionError as exc:
                raise SystemDescriptionError(f"record: {exc}", key) from None
            if component not in components:
                raise SystemDescriptionError(f"record: unknown component '{component}' in '{name}'", key)
            if components[component].variable(variable, key).type != "Real":
                raise SystemDescriptionError(f"record: {name} is not a Real variable", key)
        return names
    return [f"{c.name}.{v.name}" for c in components.values()
            for v in c.description.modelVariables if v.causality == "output" and v.type == "Real"]


def simulate(system, stop_time=10.0, step_size=1e-3, parameters=None, master=GAUSS_SEIDEL,
             start_time=0.0, progress=None, initial_exchange=True, output_interval=None):
    """Co-simulate ``system`` with a fixed communication step; return the recorded results.

    Parameters
    ----------
    system : System
        Components, connections, parameters, step order and recorded variables.
    stop_time : float
        End of the simulation [s].
    step_size : float
        Communication step size h [s]; the last step is shortened to end at ``stop_time``.
    parameters : dict, optional
        {component: {variable: value}} applied over ``system.parameters``.
    master : str
        ``"gauss-seidel"`` (default) or ``"jacobi"``; see the module docstring for the timing.
    start_time : float
        Start of the simulation [s].
    progress : callable, optional
        Called as ``progress(steps_done, steps_total)`` every few hundred steps.
    initial_exchange : bool
        Set every input from its source's initial output before leaving initialisation
        and before the first step (default).  ``False`` leaves the inputs at their start
        values until the first step is done, as ``fmpy.ssp.simulate_ssp`` does.
    output_interval : float, optional
        Record every ``output_interval`` [s] (a multiple of ``step_size``) instead of every
        step; the last step is always recorded.  For long runs: memory stays flat.

    Returns
    -------
    numpy.ndarray
        Structured array with a ``time`` field [s] and one float field per recorded
        variable, named ``component.variable``.
    """
    with Simulation(system) as simulation:
        return simulation.run(stop_time=stop_time, step_size=step_size, parameters=parameters, master=master,
                              start_time=start_time, progress=progress, initial_exchange=initial_exchange,
                              output_interval=output_interval)


class Simulation:
    """A system whose FMUs are unpacked and instantiated once, then run any number of times.

    Between runs every instance is reset with ``fmi2Reset`` (which FMI 2.0 allows from
    any state, the error state included), so a run that failed does not affect the next.
    Use as a context manager, or call :meth:`close`.

    Parameters
    ----------
    system : System
        Components, connections, parameters, step order and recorded variables.
    """

    def __init__(self, system):
        _, self.names = check_system(system)
        self.system = system
        self._workdir = tempfile.mkdtemp(prefix="cosim_")
        self.components = {}
        self._used = False
        try:
            for name, path in system.components.items():
                self.components[name] = _Component(name, path, self._workdir)
            self.order = [self.components[name] for name in system.step_order()]
            self.transfers = _transfers(system, self.components, self.order)
            self.recorders = _recorders(self.names, self.components)
            for component in self.order:
                component.instantiate()
        except BaseException:
            self.close()
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Free the instances and remove the unpacked FMUs."""
        for component in self.components.values():
            if component.fmu is not None:
                try:
                    component.fmu.freeInstance()
                except Exception:  # freeing after a failed call must not hide the failure
                    pass
                component.fmu = None
            _LOG_SINKS.pop(getattr(component, "_log_key", None), None)
        self.components = {}
        shutil.rmtree(self._workdir, ignore_errors=True)

    def run(self, stop_time=10.0, step_size=1e-3, parameters=None, master=GAUSS_SEIDEL, start_time=0.0,
            progress=None, initial_exchange=True, output_interval=None):
        """One co-simulation; the arguments are those of :func:`simulate`."""
        if master not in (GAUSS_SEIDEL, JACOBI):
            raise SystemDescriptionError(f"master = '{master}' is not one of {GAUSS_SEIDEL}, {JACOBI}")
        if not (step_size > 0 and math.isfinite(step_size)):
            raise SystemDescriptionError(f"step_size = {step_size!r} must be a finite number > 0")
        if not (stop_time > start_time and math.isfinite(stop_time)):
            raise SystemDescriptionError(f"stop_time = {stop_time!r} must be finite and > start_time = {start_time!r}")
        if parameters:
            check_system(self.system, parameters, descriptions=self.components)
        values = merge_parameters(self.system.parameters, parameters)
        order, transfers, recorders = self.order, self.transfers, self.recorders
        n_steps = max(1, math.ceil((stop_time - start_time) / step_size - 1e-9))
        every = _record_every(output_interval, step_size)
        data = np.empty((n_steps // every + 2, len(self.names) + 1))
        row = 1
        current, t = None, None
        try:
            for component in order:
                current = component
                component.messages.clear()
                if self._used:
                    component.fmu.reset()
            self._used = True
            for component in order:
                current = component
                component.fmu.setupExperiment(startTime=start_time)
                component.fmu.enterInitializationMode()
                for name, value in values.get(component.name, {}).items():
                    component.set_value(name, value)
            for component in order:
                current = component
                for transfer in transfers[component.name] if initial_exchange else ():
                    transfer.fetch()
                    transfer.deliver()
                component.fmu.exitInitializationMode()
            _record(data, 0, start_time, recorders)
            jacobi = master == JACOBI
            all_transfers = [t for c in order for t in transfers[c.name]]
            for k in range(n_steps):
                t = start_time + k * step_size
                h = min(step_size, stop_time - t) if k == n_steps - 1 else step_size
                exchange = initial_exchange or k > 0
                if jacobi and exchange:
                    for transfer in all_transfers:
                        current = transfer.source
                        transfer.fetch()
                for component in order:
                    current = component
                    for transfer in transfers[component.name] if exchange else ():
                        if not jacobi:
                            transfer.fetch()
                        transfer.deliver()
                    _check(component.do_step(component.fmu.component, t, h, fmi2True), "fmi2DoStep")
                if (k + 1) % every == 0 or k == n_steps - 1:
                    _record(data, row, t + h, recorders)
                    row += 1
                if progress is not None and (k % 500 == 0 or k == n_steps - 1):
                    progress(k + 1, n_steps)
            for component in order:
                current = component
                component.fmu.terminate()
        except FMICallException as exc:
            where = f"component '{current.name}'" if current is not None else "an FMU"
            where += " during initialisation" if t is None else f" at t = {t:.6g} s"
            messages = "; ".join(f"[{status}] {text}" for status, text in current.messages[-5:]) if current else ""
            raise CosimError(f"{where}: {str(exc).rstrip('.')}"
                             + (f"; the FMU logged: {messages}" if messages else "")) from None
        names = ["time"] + self.names
        data = data[:row]
        result = np.empty(data.shape[0], dtype=[(name, np.float64) for name in names])
        for i, name in enumerate(names):
            result[name] = data[:, i]
        return result


def _record_every(output_interval, step_size):
    if output_interval is None:
        return 1
    every = output_interval / step_size
    if not (math.isfinite(every) and every >= 1 and abs(every - round(every)) < 1e-6 * every):
        raise SystemDescriptionError(f"output_interval = {output_interval!r} must be a multiple of"
                                     f" step_size = {step_size!r}")
    return int(round(every))


def _transfers(system, components, order):
    """Per target component, the grouped transfers from each of its sources."""
    groups = {}
    for source, target in system.connections:
        (sc, sv), (tc, tv) = split_name(source), split_name(target)
        key = (tc, sc)
        groups.setdefault(key, ([], []))
        groups[key][0].append(components[sc].variable(sv).valueReference)
        groups[key][1].append(components[tc].variable(tv).valueReference)
    transfers = {c.name: [] for c in order}
    for (tc, sc), (source_vrs, target_vrs) in groups.items():
        transfers[tc].append(_Transfer(components[sc], components[tc], source_vrs, target_vrs))
    return transfers


class _Recorder:
    def __init__(self, component, vrs, columns):
        n = len(vrs)
        self.component, self.n, self.columns = component, n, columns
        self.vrs = (ctypes.c_uint32 * n)(*vrs)
        self.values = (ctypes.c_double * n)()
        self.view = np.ctypeslib.as_array(self.values)


def _recorders(names, components):
    by_component = {}
    for column, name in enumerate(names, start=1):
        component, variable = split_name(name)
        entry = by_component.setdefault(component, ([], []))
        entry[0].append(components[component].variable(variable).valueReference)
        entry[1].append(column)
    return [_Recorder(components[c], vrs, np.array(columns)) for c, (vrs, columns) in by_component.items()]


def _record(data, row, t, recorders):
    data[row, 0] = t
    for recorder in recorders:
        component = recorder.component
        _check(component.get_real(component.fmu.component, recorder.vrs, recorder.n, recorder.values), "fmi2GetReal")
        data[row, recorder.columns] = recorder.view
