"""Run a system or an SSP archive in other co-simulation engines: libcosim (OSP) and Ecos.

Each function returns what :func:`cosim.simulate` returns, and the results equal its
``master="jacobi"`` (both engines are Jacobi masters that exchange the initial outputs).
The engines are imported when a function is called.  Their quirks (libcosim aborts the process
on an FMU error on its worker threads, Ecos ignores FMU errors, ...): docs/engines.md.
"""
import numpy as np

from cosim.system import check_system, portable_values, split_name

NANOSECONDS = 1_000_000_000


def _steps(stop_time, step_size, start_time=0.0):
    return max(1, int(round((stop_time - start_time) / step_size)))


def _result(names, times, columns):
    result = np.empty(len(times), dtype=[("time", np.float64)] + [(name, np.float64) for name in names])
    result["time"] = times
    for name, column in zip(names, columns):
        result[name] = column
    return result


class EngineError(Exception):
    """An engine refused the system or failed while running it."""


# ---- libcosim -----------------------------------------------------------------------------------

def _libcosim():
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    log_output_level(CosimLogLevel.WARNING)


def _libcosim_error(what):
    from libcosimpy._internal import get_last_error_message
    return EngineError(f"libcosim: {what}: {get_last_error_message()}")


def _libcosim_run(execution, record, stop_time, step_size):
    """Observe ``record`` on ``execution``, run it, return the results."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
    references = {}
    for component, index in slaves.items():
        for variable in execution.slave_variables(index):
            references[(component, variable.name.decode())] = variable.reference
    n = _steps(stop_time, step_size)
    observer = CosimObserver.create_time_series(buffer_size=n + 10)
    execution.add_observer(observer)
    probes = []
    for name in record:
        component, variable = split_name(name)
        if (component, variable) not in references:
            raise EngineError(f"libcosim: no variable {variable} in {component}")
        probes.append((slaves[component], references[(component, variable)]))
        observer.start_time_series(*probes[-1], CosimVariableType.REAL)
    if not execution.step(n):
        raise _libcosim_error("the simulation failed")
    columns = []
    times = None
    for index, reference in probes:
        # libcosimpy 0.0.6 drops a sample when it meets step number 0: read it on its own
        t0, _, first = observer.time_series_real_samples(index, reference, from_step=0, sample_count=2)
        t, _, rest = observer.time_series_real_samples(index, reference, from_step=1, sample_count=n)
        if len(first) < 1 or len(rest) != n:
            raise EngineError(f"libcosim: {len(rest)} of {n} samples recorded")
        columns.append([first[0]] + list(rest))
        times = [t0[0] / NANOSECONDS] + [x / NANOSECONDS for x in t]
    return _result(list(record), times, columns)


def libcosim_ssp(ssp, stop_time, record, step_size):
    """Run the SSP archive ``ssp`` in libcosim for ``stop_time`` s; the step size comes from the
    archive's ``com.opensimulationplatform`` annotation (``step_size`` [s] says how many steps)."""
    from libcosimpy.CosimExecution import CosimExecution

    _libcosim()
    try:
        execution = CosimExecution.from_ssp_file(str(ssp))
    except AssertionError:
        raise _libcosim_error(f"cannot load {ssp}") from None
    return _libcosim_run(execution, record, stop_time, step_size)


def libcosim_system(system, stop_time, step_size, record=None, parameters=None):
    """Assemble ``system`` (a :class:`cosim.System`) through libcosim's API and run it."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    from cosim.system import merge_parameters

    _libcosim()
    descriptions, names = check_system(system)
    execution = CosimExecution.from_step_size(int(round(step_size * NANOSECONDS)))
    slaves, keep = {}, []
    for name in system.step_order():
        slave = CosimLocalSlave(str(system.components[name]), name)
        keep.append(slave)
        slaves[name] = execution.add_local_slave(slave)
        if slaves[name] < 0:
            raise _libcosim_error(f"cannot load {system.components[name]}")
    for source, target in system.connections:
        (sc, sv), (tc, tv) = split_name(source), split_name(target)
        status = execution.connect_real_variables(slaves[sc], descriptions[sc].variables[sv].valueReference,
                                                  slaves[tc], descriptions[tc].variables[tv].valueReference)
        if status != 0:
            raise _libcosim_error(f"cannot connect {source} -> {target}")
    for component, values in merge_parameters(system.parameters, parameters).items():
        variables = descriptions[component].variables
        for name, kind, value in portable_values(values, variables):
            setter = {"Real": execution.real_initial_value, "Integer": execution.integer_initial_value,
                      "Boolean": execution.boolean_initial_value}[kind]
            if not setter(slaves[component], variables[name].valueReference, value):
                raise _libcosim_error(f"cannot set {component}.{name}")
    return _libcosim_run(execution, record or names, stop_time, step_size)


# ---- Ecos ---------------------------------------------------------------------------------------

def _ecos_run(simulation, record, stop_time, step_size, parameter_set):
    from ecospy import SimulationListener

    identifiers = ["::".join(split_name(name)) for name in record]
    rows = []

    def sample():
        rows.append([simulation.get_time()] + [simulation.get_real(i) for i in identifiers])

    class Recorder(SimulationListener):
        def post(self, info):
            sample()

    try:
        simulation.add_listener("cosim-recorder", Recorder())
        if not simulation.init(parameter_set=parameter_set):
            from ecospy import EcosLib
            raise EngineError(f"Ecos: initialisation failed: {EcosLib.get_last_error()}")
        sample()
        simulation.step(_steps(stop_time, step_size))
        simulation.terminate()
    except EngineError:
        raise
    except Exception as exc:
        raise EngineError(f"Ecos: {exc}") from None
    data = np.array(rows)
    return _result(list(record), data[:, 0], data[:, 1:].T)


def _ecos(log_level):
    from ecospy import EcosLib
    EcosLib.set_log_level(log_level or "warn")


def ecos_ssp(ssp, stop_time, step_size, record, parameter_set=None, log_level=None):
    """Run the SSP archive ``ssp`` in Ecos with a fixed step; ``parameter_set`` names the archive's
    parameter set to apply (:func:`cosim.ssp.export_ssp` names it after the scenario).
    ``log_level``: Ecos's ("trace", "debug", "info", "warn", "err", "off"; default "warn").
    Ecos logs the FMUs' messages at level "debug" only, and goes on after an FMU's fmi2Error."""
    from ecospy import EcosSimulation

    _ecos(log_level)
    try:
        simulation = EcosSimulation(step_size=step_size, ssp_path=str(ssp))
    except Exception as exc:
        raise EngineError(f"Ecos: cannot load {ssp}: {exc}") from None
    try:
        return _ecos_run(simulation, record, stop_time, step_size, parameter_set)
    finally:
        simulation.free()


def ecos_system(system, stop_time, step_size, record=None, parameters=None, log_level=None):
    """Assemble ``system`` (a :class:`cosim.System`) through Ecos's API and run it."""
    from ecospy import EcosSimulation, EcosSimulationStructure

    from cosim.system import merge_parameters

    _ecos(log_level)
    descriptions, names = check_system(system)
    structure = EcosSimulationStructure()
    try:
        for name in system.step_order():
            structure.add_model(name, str(system.components[name]))
        for source, target in system.connections:
            structure.make_real_connection("::".join(split_name(source)), "::".join(split_name(target)))
        values = {}
        for component, settings in merge_parameters(system.parameters, parameters).items():
            for name, kind, value in portable_values(settings, descriptions[component].variables):
                values[f"{component}::{name}"] = value
        if values:
            structure.add_parameter_set("cosim", values)
        simulation = EcosSimulation(step_size=step_size, structure=structure)
    except Exception as exc:
        raise EngineError(f"Ecos: {exc}") from None
    finally:
        structure.free()
    try:
        return _ecos_run(simulation, record or names, stop_time, step_size, "cosim" if values else None)
    finally:
        simulation.free()
