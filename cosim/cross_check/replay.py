"""An FMU run alone on a table of inputs (its reference), and the entries of a tree: an FMU alone, or each
component of a closed loop with the inputs the loop gave it."""
import ctypes
import dataclasses
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.cross_check.tables import CrossCheckError, Experiment, MAX_REFERENCE_VARIABLES, REL_TOL, STEP_SIZE, STOP_TIME, Table

# ---- running one FMU alone ------------------------------------------------------------------

def model_identifier(fmu):
    from cosim.system import model_description
    md = model_description(fmu)
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise CrossCheckError(f"{fmu}: not an FMI 2.0 co-simulation FMU")
    return md.coSimulation.modelIdentifier


def input_variables(md):
    """The input variables of a model description, in its order."""
    return [v for v in md.modelVariables if v.causality == "input"]


def reference_outputs(md, limit=MAX_REFERENCE_VARIABLES):
    """The variables of ``_ref.csv``: the first ``limit`` Real outputs, in model-description order."""
    return [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"][:limit]


def _start_value(variable):
    if variable.start is None:
        raise CrossCheckError(f"input {variable.name} has no start value")
    if variable.type == "Boolean":
        return 1.0 if str(variable.start).lower() in ("true", "1") else 0.0
    return float(variable.start)


def held_inputs(md, experiment):
    """An input table holding every input at its start value, or None if there are no inputs."""
    inputs = input_variables(md)
    if not inputs:
        return None
    times = experiment.times()
    columns = [times] + [np.full(len(times), _start_value(v)) for v in inputs]
    return Table(["time"] + [v.name for v in inputs], np.column_stack(columns), _integer_names(inputs))


def _integer_names(variables):
    return frozenset(v.name for v in variables if v.type in ("Integer", "Enumeration", "Boolean"))


class _InputSetter:
    """Sets row k of an input table, grouped by FMI type."""

    def __init__(self, component, table):
        self.component = component
        self.groups = []
        if table is None:
            return
        fmu = component.fmu
        by_type = {}
        for index, name in enumerate(table.names[1:], start=1):
            variable = component.variable(name)
            if variable.causality != "input":
                raise CrossCheckError(f"{name} in the input table is {variable.causality}, not an input")
            by_type.setdefault(variable.type, []).append((variable.valueReference, index))
        setters = {"Real": (fmu.fmi2SetReal, ctypes.c_double), "Integer": (fmu.fmi2SetInteger, ctypes.c_int),
                   "Enumeration": (fmu.fmi2SetInteger, ctypes.c_int), "Boolean": (fmu.fmi2SetBoolean, ctypes.c_int)}
        for variable_type, pairs in by_type.items():
            setter, ctype = setters[variable_type]
            vrs = (ctypes.c_uint32 * len(pairs))(*[vr for vr, _ in pairs])
            columns = np.array([index for _, index in pairs])
            self.groups.append((setter, ctype, vrs, table.data[:, columns]))

    def apply(self, k):
        for setter, ctype, vrs, values in self.groups:
            row = values[k]
            items = [float(x) for x in row] if ctype is ctypes.c_double else [int(x) for x in row]
            setter(self.component.fmu.component, vrs, len(vrs), (ctype * len(vrs))(*items))


def replay(fmu, experiment, inputs=None, outputs=None, name=None):
    """Run the FMU at ``fmu`` alone over ``experiment``, setting row k of ``inputs`` before each
    ``fmi2DoStep(t_k, h)`` (and row 0 in initialisation mode); return the outputs as a :class:`Table`
    with a row per communication point (row 0 after initialisation, row k after step k)."""
    from fmpy.fmi1 import FMICallException

    from cosim.fmi import Component
    from cosim.system import ComponentDescription

    description = ComponentDescription(name or Path(fmu).stem, fmu)
    md = description.description
    outputs = list(outputs if outputs is not None else reference_outputs(md))
    n, h, t0 = experiment.n_steps, experiment.step_size, experiment.start_time
    if inputs is not None and len(inputs.data) != n + 1:
        raise CrossCheckError(f"{fmu}: the input table has {len(inputs.data)} rows, the experiment {n + 1} points")
    out_vrs = (ctypes.c_uint32 * len(outputs))(*[description.variable(o).valueReference for o in outputs])
    out_values = (ctypes.c_double * len(outputs))()
    data = np.empty((n + 1, len(outputs) + 1))
    with tempfile.TemporaryDirectory(prefix="cosim_replay_") as workdir:
        component = Component(description, workdir)
        where = "instantiation"
        try:
            component.instantiate()
            fmu_instance = component.fmu
            setter = _InputSetter(component, inputs)
            where = "initialisation"
            fmu_instance.setupExperiment(startTime=t0)
            fmu_instance.enterInitializationMode()
            setter.apply(0)
            fmu_instance.exitInitializationMode()

            def record(k, t):
                component.get_real(fmu_instance.component, out_vrs, len(outputs), out_values)
                data[k, 0] = t
                data[k, 1:] = out_values

            record(0, t0)
            for k in range(n):
                t = t0 + k * h
                where = f"t = {t:.10g} s"
                setter.apply(k)
                status = component.do_step(fmu_instance.component, t, h, 1)
                if status > 1:
                    raise FMICallException(function="fmi2DoStep", status=status)
                record(k + 1, t0 + (k + 1) * h)
            fmu_instance.terminate()
        except FMICallException as exc:
            messages = "; ".join(text for _, text in component.messages[-3:])
            raise CrossCheckError(f"{fmu} alone, at {where}: {exc}" + (f" ({messages})" if messages else "")) from None
        finally:
            component.free()
    return Table(["time"] + outputs, data)


# ---- entries: an FMU, its inputs and its reference ------------------------------------------

@dataclass
class Entry:
    """One FMU of a cross-check tree."""

    model: str                      #: the folder and file name: the FMU's modelIdentifier
    fmu: Path
    experiment: Experiment
    inputs: Table = None            #: None for an FMU without inputs
    reference: Table = None
    inputs_source: str = ""         #: where the inputs come from (one sentence, for the ReadMe)
    reference_source: str = ""
    loop_difference: float = None   #: max |replay - closed loop| if the inputs were recorded from a loop


def standalone_entry(fmu, experiment=None):
    """An FMU run alone with its inputs held at their start values."""
    from cosim.system import model_description
    md = model_description(fmu)
    model = model_identifier(fmu)
    experiment = experiment or default_experiment(md)
    inputs = held_inputs(md, experiment)
    return Entry(model, Path(fmu), experiment, inputs, replay(fmu, experiment, inputs, name=model),
                 "every input held at its start value (no loop given)" if inputs is not None else "",
                 "the FMU run alone by cosim's FMI loop")


def default_experiment(md):
    """The default experiment, starting where the FMU's DefaultExperiment starts (fmuCheck starts there)."""
    experiment = md.defaultExperiment
    start = float(experiment.startTime) if experiment is not None and experiment.startTime is not None else 0.0
    return Experiment(start, start + STOP_TIME, STEP_SIZE, REL_TOL)


def loop_entries(system, experiment, master=None, components=None, label="the loop"):
    """Entries for the components of a closed loop, their inputs recorded from it.

    The loop runs in cosim's master one step beyond ``experiment.stop_time``; a component's input
    row at ``t_k`` is what the master set before its ``fmi2DoStep(t_k, h)`` (unconnected inputs:
    their start values).  Each component is then run alone on its table (:func:`replay`);
    ``loop_difference`` is how far that is from the loop's recording (0 for FMUs that hold their
    inputs).  Raises :class:`CrossCheckError` (a component with parameters set, a loop that fails).
    """
    from cosim.master import CosimError, simulate
    from cosim.system import GAUSS_SEIDEL, describe, split_name

    master = master or GAUSS_SEIDEL
    descriptions = describe(system)
    names = list(components or system.step_order())
    for name in names:
        if system.parameters.get(name):
            raise CrossCheckError(f"component '{name}' of {label} sets parameters"
                                  f" ({', '.join(system.parameters[name])}): an FMU of a cross-check tree runs"
                                  " with its default parameters, so its reference would not be reproducible")
    n, h = experiment.n_steps, experiment.step_size
    try:
        result = simulate(dataclasses.replace(system, record=None), stop_time=experiment.start_time + (n + 1) * h,
                          step_size=h, master=master, start_time=experiment.start_time)
    except CosimError as exc:
        raise CrossCheckError(f"{label}: {exc}") from None
    position = {name: i for i, name in enumerate(system.step_order())}
    sources = {}
    for source, target in system.connections:
        sources[split_name(target)] = split_name(source)
    entries = []
    for name in names:
        description = descriptions[name]
        md = description.description
        model = model_identifier(description.path)
        inputs = input_variables(md)
        table = None
        if inputs:
            columns = [experiment.times()]
            for variable in inputs:
                if (name, variable.name) in sources:
                    sc, sv = sources[(name, variable.name)]
                    shift = 1 if master == GAUSS_SEIDEL and position[sc] < position[name] else 0
                    columns.append(result[f"{sc}.{sv}"][shift:shift + n + 1])
                else:
                    columns.append(np.full(n + 1, _start_value(variable)))
            table = Table(["time"] + [v.name for v in inputs], np.column_stack(columns), _integer_names(inputs))
        outputs = reference_outputs(md)
        reference = replay(description.path, experiment, table, outputs, name=model)
        recorded = np.column_stack([result[f"{name}.{o}"][:n + 1] for o in outputs]) if outputs else None
        difference = float(np.max(np.abs(reference.data[:, 1:] - recorded))) if outputs else 0.0
        entries.append(Entry(model, Path(description.path), experiment, table, reference,
                             f"recorded from {label} at each communication point (component '{name}')"
                             if table is not None else "",
                             f"the FMU run alone on {model}_in.csv by cosim's FMI loop; it agrees with"
                             f" {label} " + ("exactly" if difference == 0 else f"to {difference:.3g}")
                             if table is not None else
                             "the FMU run alone by cosim's FMI loop",
                             difference))
    return entries
