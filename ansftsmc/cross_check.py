"""FMI cross-check trees of FMUs, with reference results, and their validation (for users' CI).

What the FMI Cross-Check rules 4.1 (modelica/fmi-cross-check, FMI-CROSS-CHECK-RULES.md,
sections 9.1.4, 9.1.5 and appendix B; the README of that repository) ask of an exporting
tool, per FMU::

    fmus/2.0/cs/<platform>/<tool>/<version>/<Model>/
        <Model>.fmu
        <Model>_ref.csv    reference result: "time" first, then at most 9 variables (10 columns)
        <Model>_in.csv     input signals, if the FMU has inputs (all of them)
        <Model>_ref.opt    StartTime, StopTime, StepSize, RelTol
        ReadMe.txt         what the FMU is and how the files were made
        <Model>_cc.sh      the FMI Compliance Checker command (rule 9.1.2) for this folder

CSV files: comma separated, the header line names quoted with ``"`` exactly as in the
model description, numbers unquoted as C floating-point literals, no comments, at most
1 MB (an FMU at most 10 MB: fmpy's ``validate_vendor_repo``).

**Inputs are sampled at the communication points.**  FMI 2.0 co-simulation inputs
are set by the importer before each ``fmi2DoStep(t_k, h)``; these FMUs hold each input
over ``[t_k, t_k + h]``.  The rules say only that "if intermediate values are required
for continuous signals, linear interpolation is to be applied", and importers differ
between rows: fmpy's ``simulate_fmu`` interpolates linearly at ``t_k`` (and at a
duplicated time takes the later row), the FMI Compliance Checker interpolates linearly
too (and at a duplicated time takes the earlier row).  So ``<Model>_in.csv`` here has
exactly one row per communication point ``t_k = StartTime + k StepSize`` and no
duplicated time: at ``t_k`` every importer, interpolating or holding, sets the row's
value exactly.  The step is ``2^-10 s`` (about 1 ms), a short binary fraction: ``k h``
is exact in floating point, so an importer that adds ``h`` k times (the Compliance
Checker does: ``tcur = tcur + h``) lands on the rows as exactly as one that
multiplies (fmpy).  With ``h = 0.001`` the accumulated time drifts by ~1e-13 s from
the rows and the interpolation mixes neighbouring rows by a weight of ~1e-10: enough
to flip the ``sign(S)`` of a sliding-mode law.

**Reference results are the project's own runs.**  A component of a closed loop (the
paper's loop with the project's master, or any scenario) gets as ``_in.csv`` the
values its inputs had in the loop at each ``t_k`` (what the master set before the
component's ``fmi2DoStep(t_k, h)``: with Gauss-Seidel, the outputs at ``t_{k+1}`` of
the components stepped before it, at ``t_k`` of the others); its ``_ref.csv`` is the
run of the FMU *alone* on that table (an FMI loop of its own), which is also checked
against the loop's recording.  An FMU given without a loop gets its inputs held at
their start values.  The project's FMUs have committed references beside their
sources (``fmu_plant/two_link_arm/TwoLinkArm_in.csv``, ``_ref.csv``, ``_ref.opt``, ...),
written by ``ansftsmc cross-check --update-references`` and copied into the tree.

:func:`validate_tree` checks a tree: fmpy's own checks of ``validate_vendor_repo``,
the stricter model-description checks of the cross-check repository's CI, the rules
above, the input-file conventions of the FMI Compliance Checker (``fmuCheck``'s
``fmi2_read_input_file``), and a replay of every FMU with ``fmpy.simulate_fmu`` on its
``_in.csv`` against its ``_ref.csv`` (and of a ``<Model>_cc.csv`` written by
``fmuCheck``, if there is one).
"""
import csv
import ctypes
import dataclasses
import io
import math
import os
import platform as _platform
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ansftsmc.models import CONTROLLERS, PROPOSED

STEP_SIZE = 2.0 ** -10          #: communication step of the project's experiments [s] (0.0009765625)
STOP_TIME = 1.5                 #: stop time of the project's experiments [s]
START_TIME = 0.0
REL_TOL = 1e-4                  #: written to _ref.opt as the rules require; the FMUs are fixed-step
MAX_REFERENCE_VARIABLES = 9     #: variables in _ref.csv besides time (10 columns)
TOLERANCE = 1e-9                #: default replay tolerance, |y - y_ref| <= TOLERANCE * max(1, |y_ref|)
TOOL = "ansftsmc-fmu"
FMI_VERSION, FMI_TYPE = "2.0", "cs"
PLATFORMS = ("c-code", "darwin64", "linux32", "linux64", "win32", "win64")
MAX_CSV_BYTES, MAX_FMU_BYTES = 1_000_000, 10_000_000
README = "ReadMe.txt"
README_NAMES = ("ReadMe.txt", "ReadMe.md", "README.txt", "README.md")
NOT_COMPLIANT = "notCompliantWithLatestRules"

# a C floating-point literal without suffix (rules, appendix B); also what strtod and %lg read exactly
_C_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")
_C_INTEGER = re.compile(r"[+-]?\d+\Z")


class CrossCheckError(Exception):
    """A cross-check tree that cannot be made (a bad FMU, a loop that fails, conflicting models)."""


# ---- experiments and tables -------------------------------------------------------------

@dataclass(frozen=True)
class Experiment:
    """The experiment of a ``_ref.opt`` file: a fixed communication step from start to stop."""

    start_time: float = START_TIME
    stop_time: float = STOP_TIME
    step_size: float = STEP_SIZE
    rel_tol: float = REL_TOL

    def __post_init__(self):
        values = (self.start_time, self.stop_time, self.step_size, self.rel_tol)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise CrossCheckError(f"experiment {self}: every value must be a finite number")
        if not (self.step_size > 0 and self.stop_time > self.start_time):
            raise CrossCheckError(f"experiment {self}: need step_size > 0 and stop_time > start_time")
        steps = (self.stop_time - self.start_time) / self.step_size
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
            raise CrossCheckError(f"experiment {self}: stop_time - start_time must be a whole number of steps")

    @property
    def n_steps(self):
        return int(round((self.stop_time - self.start_time) / self.step_size))

    def times(self):
        """The communication points ``start + k h``, k = 0..n_steps (computed by multiplication)."""
        return self.start_time + np.arange(self.n_steps + 1) * self.step_size

    def accumulated_times(self):
        """The communication points as an importer that adds ``h`` at every step reaches them."""
        t, out = self.start_time, [self.start_time]
        for _ in range(self.n_steps):
            t = t + self.step_size
            out.append(t)
        return np.array(out)

    def time_grid_is_exact(self):
        """Whether adding ``h`` step by step gives exactly ``start + k h`` at every point."""
        return bool(np.array_equal(self.times(), self.accumulated_times()))

    def opt_text(self):
        # fmpy.util.read_ref_opt_file takes "Name, number" lines: no comments and no
        # non-numeric optional element (SolverType, FixedStep would make it fail).
        return "".join(f"{name}, {_number(value)}\n" for name, value in (
            ("StartTime", self.start_time), ("StopTime", self.stop_time),
            ("StepSize", self.step_size), ("RelTol", self.rel_tol)))

    @classmethod
    def read(cls, path):
        from fmpy.util import read_ref_opt_file
        opts = read_ref_opt_file(str(path))
        return cls(opts["StartTime"], opts["StopTime"], opts["StepSize"], opts["RelTol"])


def _number(value, integer=False):
    """A value as written to the CSV files: a C literal that reads back to the same double."""
    if integer:
        return str(int(value))
    value = float(value)
    if not math.isfinite(value):
        raise CrossCheckError(f"{value!r} cannot be written to a cross-check CSV file (only finite numbers)")
    return repr(value)


@dataclass
class Table:
    """A cross-check CSV table: ``names`` (``"time"`` first) and ``data`` (rows x columns)."""

    names: list
    data: np.ndarray
    integer_columns: frozenset = frozenset()

    @property
    def time(self):
        return self.data[:, 0]

    def column(self, name):
        return self.data[:, self.names.index(name)]

    def text(self):
        """The file's text: quoted names (``"`` doubled inside a name), LF line ends, no trailing separator."""
        lines = [",".join('"' + name.replace('"', '""') + '"' for name in self.names)]
        integer = [name in self.integer_columns for name in self.names]
        for row in self.data:
            lines.append(",".join(_number(value, is_int) for value, is_int in zip(row, integer)))
        return "\n".join(lines) + "\n"

    def write(self, path):
        Path(path).write_text(self.text(), newline="")

    def structured(self):
        """The table as a numpy structured array (as ``fmpy.simulate_fmu`` takes inputs)."""
        array = np.empty(len(self.data), dtype=[(name, np.float64) for name in self.names])
        for i, name in enumerate(self.names):
            array[name] = self.data[:, i]
        return array


class TableError(Exception):
    """A CSV file that does not follow the cross-check rules (appendix B)."""


def read_table(path):
    """Read a cross-check CSV file strictly (appendix B of the rules); raise :class:`TableError`."""
    raw = Path(path).read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TableError(f"not UTF-8 text: {exc}") from None
    lines = text.replace("\r\n", "\n").split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    if len(lines) < 2:
        raise TableError("needs a header line and at least one data line")
    header = lines[0]
    names = next(csv.reader([header], delimiter=",", quotechar='"', strict=True))
    quoted = ",".join('"' + n.replace('"', '""') + '"' for n in names)
    if header != quoted:
        raise TableError(f"the header must list the names quoted with \" and separated by commas: {header[:80]!r}")
    if names[0] != "time":
        raise TableError(f"the first column must be \"time\", not {names[0]!r}")
    if len(set(names)) != len(names):
        raise TableError("a name appears twice in the header")
    data = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            raise TableError(f"line {number} is empty (no empty lines or comments after the header)")
        fields = line.split(",")
        if len(fields) != len(names):
            raise TableError(f"line {number} has {len(fields)} fields, the header {len(names)}"
                             " (no separator at the end of a line)")
        for value in fields:
            if not _C_NUMBER.match(value):
                raise TableError(f"line {number}: {value!r} is not an unquoted C floating-point literal")
        data.append([float(value) for value in fields])
    array = np.array(data, dtype=np.float64)
    if not np.all(np.isfinite(array)):
        raise TableError("values must be finite numbers")
    if np.any(np.diff(array[:, 0]) < 0):
        raise TableError("the time column is not monotonically increasing")
    return Table(names, array)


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
    with tempfile.TemporaryDirectory(prefix="ansftsmc_replay_") as workdir:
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
                 "the FMU run alone by ansftsmc's own FMI loop")


def default_experiment(md):
    """The project's experiment, starting where the FMU's DefaultExperiment starts (fmuCheck starts there)."""
    experiment = md.defaultExperiment
    start = float(experiment.startTime) if experiment is not None and experiment.startTime is not None else 0.0
    return Experiment(start, start + STOP_TIME, STEP_SIZE, REL_TOL)


def loop_entries(system, experiment, master=None, components=None, label="the loop"):
    """Entries for the components of a closed loop, their inputs recorded from it.

    The loop is co-simulated by the project's master (:func:`cosim.simulate`) one step
    beyond ``experiment.stop_time``, recording every output.  Component ``c``'s input
    row at ``t_k`` is what the master set before ``c``'s ``fmi2DoStep(t_k, h)``: with
    Gauss-Seidel the source's output at ``t_{k+1}`` if the source is stepped before
    ``c``, else at ``t_k``; with Jacobi always at ``t_k``.  Unconnected inputs are held
    at their start values.  Each component is then run alone on its table
    (:func:`replay`), which gives its reference; ``loop_difference`` says how far
    that is from the loop's recording (0 for the project's FMUs).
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
                             f"the FMU run alone on {model}_in.csv by ansftsmc's own FMI loop; it agrees with"
                             f" {label} " + ("exactly" if difference == 0 else f"to {difference:.3g}")
                             if table is not None else
                             "the FMU run alone by ansftsmc's own FMI loop",
                             difference))
    return entries


def scenario_entries(path, fmu_dir, experiment=None):
    """Entries for every component of a scenario file (``ansftsmc run`` format), inputs from its loop."""
    from ansftsmc.paper import load
    scenario = load(path, fmu_dir=fmu_dir)
    experiment = experiment or Experiment(scenario.start_time, scenario.start_time + STOP_TIME, STEP_SIZE, REL_TOL)
    return loop_entries(scenario.system, experiment, scenario.master, label=f"the loop of {path}")


#: the project's loops: controller FMU of the paper loop -> the components whose inputs it records
#: (the paper's controller's loop records all three; each other controller's, the controller)
PROJECT_LOOPS = {f"{controller}.fmu": ("controller", "plant", "reference") if controller == PROPOSED else ("controller",)
                 for controller in CONTROLLERS}


def _paper_label(controller):
    return (f"the paper's closed loop PaperTrajectory -> {controller} -> TwoLinkArm (ansftsmc's master,"
            " Gauss-Seidel in the order controller, plant, reference)")


def project_entries(fmu_dir, experiment=None, log=lambda *_: None):
    """Entries for the project's FMUs (:data:`ansftsmc.build.MODELS`), inputs from the paper's loops."""
    from ansftsmc.build import MODELS
    from ansftsmc.paper import paper_system

    experiment = experiment or Experiment()
    entries = {}
    for controller, components in PROJECT_LOOPS.items():
        log(f"recording {_paper_label(Path(controller).stem)}")
        for entry in loop_entries(paper_system(fmu_dir, controller_fmu=controller), experiment,
                                  components=components, label=_paper_label(Path(controller).stem)):
            entries[entry.model] = entry
    missing = sorted(set(MODELS) - set(entries))
    if missing:
        raise CrossCheckError(f"no loop records the inputs of {', '.join(missing)}: add it to PROJECT_LOOPS")
    return [entries[model] for model in MODELS]


# ---- committed references beside each model ---------------------------------------------------

def reference_folder(model):
    """The source folder of a project model, where its committed references live."""
    from ansftsmc.build import MODELS, ROOT
    module = MODELS[model][0]
    return ROOT.joinpath(*module.split(".")[:-1])


def reference_files(model):
    """``(in.csv, ref.csv, ref.opt)`` paths of a project model's committed references."""
    folder = reference_folder(model)
    return folder / f"{model}_in.csv", folder / f"{model}_ref.csv", folder / f"{model}_ref.opt"


def update_references(fmu_dir, experiment=None, log=print):
    """Regenerate the committed references of the project's models from the current FMUs; return the paths."""
    written = []
    for entry in project_entries(fmu_dir, experiment, log=log):
        in_path, ref_path, opt_path = reference_files(entry.model)
        if entry.inputs is not None:
            entry.inputs.write(in_path)
            written.append(in_path)
        elif in_path.exists():
            in_path.unlink()
        entry.reference.write(ref_path)
        opt_path.write_text(entry.experiment.opt_text())
        written += [ref_path, opt_path]
        if entry.loop_difference:
            log(f"warning: {entry.model} alone differs from its loop by {entry.loop_difference:.3g}")
    return written


def committed_entry(model, fmu, experiment=None):
    """The entry of a project model from its committed references, or None if they are missing or
    were made for another experiment."""
    in_path, ref_path, opt_path = reference_files(model)
    if not (ref_path.is_file() and opt_path.is_file()):
        return None
    committed = Experiment.read(opt_path)
    if experiment is not None and committed != experiment:
        return None
    from ansftsmc.build import ROOT
    inputs = read_table(in_path) if in_path.is_file() else None
    if inputs is not None:
        from cosim.system import model_description
        inputs.integer_columns = _integer_names(input_variables(model_description(fmu)))
    controller = model if f"{model}.fmu" in PROJECT_LOOPS else PROPOSED    # the loop it was recorded from
    return Entry(model, Path(fmu), committed, inputs, read_table(ref_path),
                 f"recorded from {_paper_label(controller)}" if inputs is not None else "",
                 f"the project's committed reference {ref_path.relative_to(ROOT)} (the FMU run alone on its"
                 " _in.csv; written by `ansftsmc cross-check --update-references`)")


# ---- the tree -------------------------------------------------------------------------------

def current_platform():
    """The cross-check platform name of this machine (linux64, win64, darwin64, ...)."""
    bits = "64" if _platform.architecture()[0] == "64bit" else "32"
    system = _platform.system()
    return {"Linux": "linux", "Windows": "win", "Darwin": "darwin"}.get(system, system.lower()) + bits


def model_folder(out, model, tool=TOOL, version=None, platform=None):
    from ansftsmc.build import project_version
    return (Path(out) / "fmus" / FMI_VERSION / FMI_TYPE / (platform or current_platform()) / tool
            / (version or project_version()) / model)


def fmucheck_command(entry, platform=None):
    """The FMI Compliance Checker command for the entry's folder (run there)."""
    e, m = entry.experiment, entry.model
    inputs = f" -i {m}_in.csv" if entry.inputs is not None else ""
    return (f'"${{FMUCHECK:-fmuCheck.{platform or current_platform()}}}" -k cs -n 0 -h {_number(e.step_size)}'
            f" -s {_number(e.stop_time)}{inputs} -o {m}_cc.csv -e {m}_cc.log {m}.fmu")


def _run_time_needs(md):
    """What the FMU of model description ``md`` needs at run time, for its ReadMe.txt."""
    if md.coSimulation is not None and not md.coSimulation.needsExecutionTool:
        return ["Needs at run time: nothing but Linux x86-64 with a recent enough glibc; the FMU carries its own",
                "CPython runtime (needsExecutionTool=\"false\"; the description above says which, and the glibc",
                "it needs). No license check."]
    return ["Needs at run time: a CPython 3 interpreter with a shared libpython (needsExecutionTool=\"true\");",
            "the FMU's binary loads it (set ANSFTSMC_LIBPYTHON to choose one). No license check."]


def readme_text(entry, tool, version, platform):
    from cosim.system import model_description
    md = model_description(entry.fmu)
    e, m = entry.experiment, entry.model
    lines = [f"{m} - FMI {md.fmiVersion} co-simulation FMU, {platform}, exported by {tool} {version}", "",
             f"Model name: {md.modelName}", f"Description: {md.description or ''}",
             f"Generation tool: {md.generationTool or tool}", f"GUID: {md.guid}",
             "FMI version: 2.0", "FMI type: Co-Simulation", f"Platform: {platform}", "",
             *_run_time_needs(md), "",
             f"Experiment ({m}_ref.opt): StartTime {_number(e.start_time)} s, StopTime {_number(e.stop_time)} s,"
             f" fixed communication step StepSize {_number(e.step_size)} s"
             + (" (a binary fraction: t_k = StartTime + k*StepSize is exact in floating point, whether an importer"
                " multiplies or adds the step)" if e.time_grid_is_exact() else "")
             + "; RelTol is not used (fixed-step FMU).", ""]
    if entry.inputs is not None:
        lines += [f"Inputs ({m}_in.csv): {', '.join(entry.inputs.names[1:])};",
                  f"  {entry.inputs_source}.",
                  "  One row per communication point t_k = StartTime + k*StepSize and no duplicated time, so an",
                  "  importer that sets the inputs at t_k, by linear interpolation or by holding the last row,",
                  "  gets each row's value exactly. The FMU holds every input over [t_k, t_k + StepSize].",
                  ""]
    else:
        lines += ["Inputs: none.", ""]
    lines += [f"Reference ({m}_ref.csv): {', '.join(entry.reference.names[1:])} at every communication point;",
              f"  {entry.reference_source}.", "",
              "Reproduce with FMPy (the communication step is output_interval; step_size alone is not used",
              "for co-simulation):",
              f"  fmpy.simulate_fmu('{m}.fmu', start_time={_number(e.start_time)}, stop_time={_number(e.stop_time)},",
              f"      output_interval={_number(e.step_size)}"
              + (f", input=fmpy.util.read_csv('{m}_in.csv')" if entry.inputs is not None else "")
              + f", output={entry.reference.names[1:]!r})",
              f"Reproduce with the FMI Compliance Checker (writes {m}_cc.csv; see {m}_cc.sh):",
              f"  {fmucheck_command(entry, platform)}",
              "Check everything: ansftsmc validate --cross-check <the folder holding fmus/>", ""]
    return "\n".join(lines)


def write_tree(out, entries, tool=TOOL, version=None, platform=None):
    """Write the cross-check tree of ``entries`` under ``out``; return the model folders."""
    from ansftsmc.build import project_version
    version = version or project_version()
    platform = platform or current_platform()
    if platform not in PLATFORMS:
        raise CrossCheckError(f"platform {platform!r} is not one of {', '.join(PLATFORMS)}")
    for label, value in (("tool", tool), ("version", version)):
        if not value or "/" in value or "\\" in value or value in (".", ".."):
            raise CrossCheckError(f"{label} {value!r} cannot be a folder name")
    seen = {}
    for entry in entries:
        if entry.model in seen:
            raise CrossCheckError(f"two FMUs are named {entry.model}: {seen[entry.model]} and {entry.fmu}"
                                  " (give only one; --no-project leaves out the project's FMUs)")
        seen[entry.model] = entry.fmu
    folders = []
    for entry in entries:
        folder = model_folder(out, entry.model, tool, version, platform)
        if folder.exists():
            shutil.rmtree(folder)      # no stale file (an old _cc.csv, an input file the FMU lost)
        folder.mkdir(parents=True)
        m = entry.model
        shutil.copyfile(entry.fmu, folder / f"{m}.fmu")
        if entry.inputs is not None:
            entry.inputs.write(folder / f"{m}_in.csv")
        entry.reference.write(folder / f"{m}_ref.csv")
        (folder / f"{m}_ref.opt").write_text(entry.experiment.opt_text())
        (folder / README).write_text(readme_text(entry, tool, version, platform))
        script = folder / f"{m}_cc.sh"
        script.write_text("#!/bin/sh\n"
                          "# FMI Compliance Checker run of this FMU (cross-check rules 9.1.2): simulates it with the\n"
                          f"# inputs of {m}_in.csv over the experiment of {m}_ref.opt and writes every output at\n"
                          f"# every step to {m}_cc.csv (then: ansftsmc validate --cross-check compares it with\n"
                          f"# {m}_ref.csv). FMUCHECK: the checker's executable (default: on PATH).\n"
                          f'cd "$(dirname "$0")" && exec {fmucheck_command(entry, platform)}\n')
        script.chmod(0o755)
        folders.append(folder)
    return folders


def cross_check(out, fmu_dir, fmus=(), scenarios=(), project=True, experiment=None, tool=TOOL, version=None,
                platform=None, log=print):
    """Write the tree for the project's FMUs (committed references), scenario components and FMU files."""
    entries = []
    if project:
        from ansftsmc.build import MODELS
        committed = {model: committed_entry(model, Path(fmu_dir) / f"{model}.fmu", experiment) for model in MODELS}
        generated = {}
        if not all(committed.values()):
            generated = {e.model: e for e in project_entries(fmu_dir, experiment, log=log)}
        entries += [committed[model] or generated[model] for model in MODELS]
    for scenario in scenarios:
        entries += scenario_entries(scenario, fmu_dir, experiment)
    for fmu in fmus:
        if not Path(fmu).is_file():
            raise CrossCheckError(f"{fmu}: no such file")
        entries.append(standalone_entry(fmu, experiment))
    if not entries:
        raise CrossCheckError("no FMU to write: give --fmu or --scenario, or leave out --no-project")
    folders = write_tree(out, entries, tool, version, platform)
    for entry, folder in zip(entries, folders):
        log(f"wrote {folder} ({'committed reference' if entry.reference_source.startswith('the project') else 'generated'})")
    return folders


# ---- validation -------------------------------------------------------------------------------

@dataclass
class FolderReport:
    """What :func:`validate_tree` found in one model folder."""

    folder: Path
    problems: list = field(default_factory=list)
    notes: list = field(default_factory=list)     #: facts worth a line in the log, not problems
    summary: str = ""                             #: what the replay found, when it passed

    @property
    def ok(self):
        return not self.problems


def find_model_folders(out):
    """The ``fmus/<FMI version>/<type>/<platform>/<tool>/<version>/<model>`` folders under ``out``."""
    root = Path(os.path.normpath(out)) / "fmus"
    return sorted(p for p in root.glob("*/*/*/*/*/*") if p.is_dir())


def fmucheck_input_problems(path, md):
    """Problems the FMI Compliance Checker's input reader (``fmi2_read_input_file``, fmuCheck
    2.0.2b1 and later) would have with the input file at ``path``, plus the rules' stricter ones.

    fmuCheck reads the first column name as ``time`` or ``"time"`` and takes the character after
    it as the separator; reads each further name up to the separator or the line end, a quoted
    name up to a closing quote followed by the separator, CR or LF (``""`` inside stands for
    ``"``); accepts LF or CR LF; looks every name up in the model description (inputs and
    parameters only); then reads rows as ``%lg`` numbers (``%d`` for Integer and Boolean, 0 or
    1), each followed directly by the separator.  (fmuCheck 2.0.1 and older accept only an
    unquoted ``time`` and reject a quoted last name: the cross-check rules require quotes.)
    """
    problems = []
    raw = Path(path).read_bytes()
    if raw.startswith(b'"time"'):
        position = 6
    elif raw.startswith(b"time"):
        position = 4
    else:
        return ["fmuCheck: 'Input file must be a CSV file with a header. First column must be time.'"
                " (the header must start with \"time\", lower case)"]
    if len(raw) <= position:
        return ["fmuCheck: the file ends after the time column"]
    separator = raw[position:position + 1]
    if separator != b",":
        problems.append(f"the separator after time is {separator!r}: the cross-check rules want a comma"
                        " (fmuCheck would take it as the separator)")
    variables = {v.name: v for v in md.modelVariables}
    names, index = [], position + 1
    name, quoted, in_name = bytearray(), False, False
    while True:
        if index >= len(raw):
            problems.append("fmuCheck: 'Unexpected end of file or error processing input file header'")
            return problems
        c = raw[index:index + 1]
        if not in_name and not name and c == b'"':
            quoted, in_name, index = True, True, index + 1
            continue
        if quoted:
            if c == b'"':
                following = raw[index + 1:index + 2]
                if following == b'"':
                    name += b'"'
                    index += 2
                    continue
                if following in (separator, b"\r", b"\n"):
                    quoted = False
                    index += 1
                    continue
                problems.append(f"fmuCheck: 'Variable name in input file is not correctly quoted: {name.decode()}'")
                return problems
            name += c
            index += 1
            continue
        if c == b"\r":
            if raw[index + 1:index + 2] != b"\n":
                problems.append("fmuCheck: 'Expected CR+LF or just LF as end of line in input file'")
                return problems
            index += 1
            continue
        if c in (separator, b"\n"):
            names.append(name.decode("utf-8", "replace"))
            name, in_name = bytearray(), False
            index += 1
            if c == b"\n":
                break
            continue
        name += c
        in_name = True
        index += 1
    header = raw[:index].decode("utf-8", "replace").rstrip("\r\n")
    expected = ",".join('"' + n.replace('"', '""') + '"' for n in ["time"] + names)
    if header != expected:
        problems.append("the header's names must each be quoted with \" (cross-check rules, appendix B)")
    for n in names:
        variable = variables.get(n)
        if variable is None:
            problems.append(f"fmuCheck: 'Cannot find input variable '{n}' in the model description'")
        elif variable.causality not in ("input", "parameter"):
            problems.append(f"fmuCheck: 'Variables in the input file must be either parameters or inputs."
                            f" '{n}' is neither.'")
        elif variable.causality != "input":
            problems.append(f"{n} is a parameter: fmuCheck would set it, but the cross-check rules want"
                            " the input variables in the input file")
    kinds = [variables[n].type if n in variables else "Real" for n in names]
    body = raw[index:].decode("utf-8", "replace").replace("\r\n", "\n")
    lines = body.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    for number, line in enumerate(lines, start=2):
        if not line.strip():
            problems.append(f"line {number} is empty: fmuCheck skips it, fmpy.util.read_csv fails on it")
            break
        fields = line.split(separator.decode())
        if len(fields) != len(names) + 1:
            problems.append(f"fmuCheck: line {number} has {len(fields) - 1} values for {len(names)} names"
                            " ('Expected separator character')")
            break
        bad = next((f for f in fields[:1] if not _C_NUMBER.match(f)), None)
        for value, kind in zip(fields[1:], kinds):
            pattern = _C_INTEGER if kind in ("Integer", "Enumeration", "Boolean") else _C_NUMBER
            if not pattern.match(value) or (kind == "Boolean" and value not in ("0", "1")):
                bad = value if bad is None else bad
        if bad is not None:
            problems.append(f"fmuCheck: 'Error parsing input file data' at line {number}: {bad!r}")
            break
    return problems


def _differences(result_time, result_columns, reference, tolerance, label):
    """Problems comparing result columns {name: values} with a reference Table, row by row."""
    problems = []
    if len(result_time) != len(reference.time) or np.any(result_time != reference.time):
        same = min(len(result_time), len(reference.time))
        first = next((k for k in range(same) if result_time[k] != reference.time[k]), same)
        return [f"{label}: its time points differ from {len(reference.time)} rows of the reference"
                f" ({len(result_time)} rows; first difference at row {first})"], 0.0
    worst = 0.0
    for name in reference.names[1:]:
        if name not in result_columns:
            problems.append(f"{label}: has no column {name}")
            continue
        y_ref = reference.column(name)
        diff = np.abs(np.asarray(result_columns[name], dtype=float) - y_ref)
        worst = max(worst, float(np.max(diff)) if len(diff) else 0.0)
        bound = tolerance * np.maximum(1.0, np.abs(y_ref))
        bad = np.flatnonzero(~(diff <= bound))
        if len(bad):
            k = bad[0]
            problems.append(f"{label}: {name} differs from the reference by {diff[k]:.3g} at t = {reference.time[k]:.10g} s"
                            f" ({len(bad)} of {len(diff)} rows beyond {tolerance:g} x max(1, |ref|))")
    return problems, worst


def read_fmucheck_output(path):
    """Read a result CSV written by fmuCheck (``-o``: quoted names, CR LF, ``%.16E`` values) -> Table."""
    text = Path(path).read_text().replace("\r\n", "\n")
    rows = list(csv.reader(io.StringIO(text), delimiter=",", quotechar='"'))
    rows = [r for r in rows if r]
    names = rows[0]
    return Table(names, np.array([[float(x) for x in r] for r in rows[1:]], dtype=np.float64))


def validate_folder(folder, tolerance=TOLERANCE, simulate=True):
    """Check one model folder of a cross-check tree; return a :class:`FolderReport`."""
    from fmpy import read_model_description
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

    folder = Path(folder)
    report = FolderReport(folder)
    problems, notes = report.problems, report.notes
    m = folder.name
    fmu = folder / f"{m}.fmu"
    segments = folder.parts[-7:]
    if segments[1] != FMI_VERSION or segments[2] != FMI_TYPE or segments[3] not in PLATFORMS:
        problems.append(f"the folder is not fmus/2.0/cs/<platform>/<tool>/<version>/{m} with a platform of"
                        f" {', '.join(PLATFORMS)}: fmpy's validator skips it")
    if (folder / NOT_COMPLIANT).exists():
        problems.append(f"{NOT_COMPLIANT} is present: it marks the FMU as not compliant and fmpy's validator"
                        " then skips its checks")
    if not fmu.is_file():
        problems.append(f"no {m}.fmu")
        return report
    problems += [f"fmpy validate_vendor_repo: {p}" for p in validate_test_fmu(str(folder))]
    try:
        md = read_model_description(str(fmu), validate=True, validate_variable_names=True,
                                    validate_model_structure=True)
    except Exception as exc:
        problems.append(f"{m}.fmu: the model description fails the checks of the cross-check repository's CI: {exc}")
        return report
    if md.coSimulation is None:
        return report
    if not any((folder / name).is_file() for name in README_NAMES):
        problems.append(f"no {README} (or ReadMe.md) describing the FMU")
    opt_path = folder / f"{m}_ref.opt"
    try:
        experiment = Experiment.read(opt_path)
    except Exception as exc:
        problems.append(f"{m}_ref.opt: {exc}")
        return report
    variables = {v.name: v for v in md.modelVariables}
    inputs = [v.name for v in input_variables(md)]

    ref_path = folder / f"{m}_ref.csv"
    try:
        reference = read_table(ref_path)
    except (OSError, TableError) as exc:
        problems.append(f"{m}_ref.csv: {exc}")
        return report
    if len(reference.names) > MAX_REFERENCE_VARIABLES + 1:
        problems.append(f"{m}_ref.csv has {len(reference.names) - 1} variables; the rules recommend at most 10"
                        f" (this project keeps {MAX_REFERENCE_VARIABLES} and time)")
    for name in reference.names[1:]:
        if name not in variables:
            problems.append(f"{m}_ref.csv: {name} is not a variable of the model description")
    if reference.time[0] > experiment.start_time or reference.time[-1] < experiment.stop_time:
        problems.append(f"{m}_ref.csv covers [{reference.time[0]:g}, {reference.time[-1]:g}] s, not StartTime"
                        f" {experiment.start_time:g} to StopTime {experiment.stop_time:g}")

    in_path = folder / f"{m}_in.csv"
    table = None
    if inputs and not in_path.is_file():
        problems.append(f"the FMU has inputs ({', '.join(inputs)}) but there is no {m}_in.csv")
    elif not inputs and in_path.is_file():
        problems.append(f"{m}_in.csv is present but the FMU has no inputs")
    elif inputs:
        try:
            table = read_table(in_path)
        except (OSError, TableError) as exc:
            problems.append(f"{m}_in.csv: {exc}")
        if table is not None:
            columns = table.names[1:]
            missing = [n for n in inputs if n not in columns]
            extra = [n for n in columns if n not in inputs]
            if missing:
                problems.append(f"{m}_in.csv has no column for the inputs {', '.join(missing)}")
            if extra:
                problems.append(f"{m}_in.csv: {', '.join(extra)} are not inputs of the model description")
            if np.any(np.diff(table.time) == 0):
                problems.append(f"{m}_in.csv has a duplicated time: importers disagree there (fmpy takes the"
                                " later row, fmuCheck the earlier one)")
            times = experiment.times()
            if len(table.time) != len(times) or np.any(table.time != times):
                problems.append(f"{m}_in.csv: the rows are not the {len(times)} communication points StartTime +"
                                " k*StepSize, so importers would interpolate between rows")
            problems += [f"{m}_in.csv: {p}" for p in fmucheck_input_problems(in_path, md)]
            for variable in (variables[n] for n in columns if n in variables):
                if variable.variability == "discrete" and variable.type == "Real":
                    notes.append(f"{variable.name} is a discrete input: importers hold it instead of interpolating")
    if not experiment.time_grid_is_exact():
        notes.append(f"StepSize {experiment.step_size!r} is not exact in floating point: an importer that adds"
                     " it step by step (fmuCheck) drifts off the rows of the input file and interpolates between"
                     " them, and (k+1)*h - k*h, fmpy's step, differs from h in the last bits")
    from fmpy.util import read_csv as fmpy_read_csv
    for path, ours in ((in_path, table), (ref_path, reference)):
        if ours is None:
            continue
        try:
            names = list(fmpy_read_csv(str(path)).dtype.names)
        except Exception as exc:
            problems.append(f"{path.name}: fmpy.util.read_csv cannot read it: {exc}")
            continue
        if names != ours.names:
            problems.append(f"{path.name}: fmpy.util.read_csv reads the names as {names}")

    if simulate and not problems:
        from fmpy import simulate_fmu
        try:
            result = simulate_fmu(str(fmu), start_time=experiment.start_time, stop_time=experiment.stop_time,
                                  output_interval=experiment.step_size, step_size=experiment.step_size,
                                  relative_tolerance=experiment.rel_tol, fmi_type="CoSimulation",
                                  input=table.structured() if table is not None else None,
                                  output=reference.names[1:])
        except Exception as exc:
            problems.append(f"fmpy.simulate_fmu of {m}.fmu failed: {exc}")
            return report
        found, worst = _differences(result["time"], {n: result[n] for n in result.dtype.names[1:]}, reference,
                                    tolerance, f"fmpy {_fmpy_version()} replay")
        problems += found
        if not found:
            report.summary = (f"fmpy {_fmpy_version()} replay{' of ' + m + '_in.csv' if table is not None else ''}:"
                              f" {len(reference.time)} rows x {len(reference.names) - 1} variables,"
                              f" max |diff| {worst:.3g}")
    cc_path = folder / f"{m}_cc.csv"
    if cc_path.is_file():
        try:
            cc = read_fmucheck_output(cc_path)
            found, worst = _differences(cc.time, {n: cc.column(n) for n in cc.names[1:]}, reference, tolerance,
                                        f"{m}_cc.csv")
        except Exception as exc:
            found, worst = [f"{m}_cc.csv cannot be read: {exc}"], 0.0
        problems += found
        if not found:
            notes.append(f"{m}_cc.csv (fmuCheck's result): {len(cc.time)} rows, max |diff| {worst:.3g}")
    return report


def _fmpy_version():
    import fmpy
    return fmpy.__version__


def validate_tree(out, tolerance=TOLERANCE, simulate=True):
    """Validate every model folder of the cross-check tree under ``out``; return the reports
    (an empty list if there is none: the caller should treat that as a problem)."""
    return [validate_folder(folder, tolerance, simulate) for folder in find_model_folders(out)]
