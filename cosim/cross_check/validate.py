"""Validating a cross-check tree: fmpy's checks, the rules, the Compliance Checker's input conventions,
and a replay of every FMU against its reference."""
import csv
import io
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.cross_check.tables import Experiment, FMI_TYPE, FMI_VERSION, MAX_REFERENCE_VARIABLES, NOT_COMPLIANT, PLATFORMS, README, README_NAMES, TOLERANCE, Table, TableError, _C_INTEGER, _C_NUMBER, read_table
from cosim.cross_check.replay import input_variables, replay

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
    """Problems fmuCheck's input reader (``fmi2_read_input_file``, 2.0.2b1 and later; see docs/ci-kit.md)
    would have with the input file at ``path``, plus the rules' stricter ones."""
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


def _check_layout(folder, m, problems):
    """The folder's place in the tree, and no notCompliant marker."""
    segments = folder.parts[-7:]
    if segments[1] != FMI_VERSION or segments[2] != FMI_TYPE or segments[3] not in PLATFORMS:
        problems.append(f"the folder is not fmus/2.0/cs/<platform>/<tool>/<version>/{m} with a platform of"
                        f" {', '.join(PLATFORMS)}: fmpy's validator skips it")
    if (folder / NOT_COMPLIANT).exists():
        problems.append(f"{NOT_COMPLIANT} is present: it marks the FMU as not compliant and fmpy's validator"
                        " then skips its checks")


def _check_reference(folder, m, experiment, variables, problems):
    """``<Model>_ref.csv``: readable, at most 10 columns, of the FMU's variables, over the experiment;
    the table or None."""
    try:
        reference = read_table(folder / f"{m}_ref.csv")
    except (OSError, TableError) as exc:
        problems.append(f"{m}_ref.csv: {exc}")
        return None
    if len(reference.names) > MAX_REFERENCE_VARIABLES + 1:
        problems.append(f"{m}_ref.csv has {len(reference.names) - 1} variables; the rules recommend at most 10"
                        f" (a tree written here keeps {MAX_REFERENCE_VARIABLES} and time)")
    for name in reference.names[1:]:
        if name not in variables:
            problems.append(f"{m}_ref.csv: {name} is not a variable of the model description")
    if reference.time[0] > experiment.start_time or reference.time[-1] < experiment.stop_time:
        problems.append(f"{m}_ref.csv covers [{reference.time[0]:g}, {reference.time[-1]:g}] s, not StartTime"
                        f" {experiment.start_time:g} to StopTime {experiment.stop_time:g}")
    return reference


def _check_inputs(folder, m, md, experiment, variables, problems, notes):
    """``<Model>_in.csv``: there exactly when the FMU has inputs, one column per input, one row per
    communication point, readable by fmuCheck; the table or None."""
    inputs = [v.name for v in input_variables(md)]
    in_path = folder / f"{m}_in.csv"
    if inputs and not in_path.is_file():
        problems.append(f"the FMU has inputs ({', '.join(inputs)}) but there is no {m}_in.csv")
        return None
    if not inputs:
        if in_path.is_file():
            problems.append(f"{m}_in.csv is present but the FMU has no inputs")
        return None
    try:
        table = read_table(in_path)
    except (OSError, TableError) as exc:
        problems.append(f"{m}_in.csv: {exc}")
        return None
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
    return table


def _check_fmpy_reads(folder, m, table, reference, problems):
    """fmpy's own CSV reader reads the names of both tables as they are."""
    from fmpy.util import read_csv as fmpy_read_csv
    for path, ours in ((folder / f"{m}_in.csv", table), (folder / f"{m}_ref.csv", reference)):
        if ours is None:
            continue
        try:
            names = list(fmpy_read_csv(str(path)).dtype.names)
        except Exception as exc:
            problems.append(f"{path.name}: fmpy.util.read_csv cannot read it: {exc}")
            continue
        if names != ours.names:
            problems.append(f"{path.name}: fmpy.util.read_csv reads the names as {names}")


def _replay(fmu, m, experiment, table, reference, tolerance, report):
    """fmpy's simulate_fmu of the FMU on its inputs, against its reference; False if it did not run."""
    from fmpy import simulate_fmu
    try:
        result = simulate_fmu(str(fmu), start_time=experiment.start_time, stop_time=experiment.stop_time,
                              output_interval=experiment.step_size, step_size=experiment.step_size,
                              relative_tolerance=experiment.rel_tol, fmi_type="CoSimulation",
                              input=table.structured() if table is not None else None,
                              output=reference.names[1:])
    except Exception as exc:
        report.problems.append(f"fmpy.simulate_fmu of {m}.fmu failed: {exc}")
        return False
    found, worst = _differences(result["time"], {n: result[n] for n in result.dtype.names[1:]}, reference,
                                tolerance, f"fmpy {_fmpy_version()} replay")
    report.problems += found
    if not found:
        report.summary = (f"fmpy {_fmpy_version()} replay{' of ' + m + '_in.csv' if table is not None else ''}:"
                          f" {len(reference.time)} rows x {len(reference.names) - 1} variables,"
                          f" max |diff| {worst:.3g}")
    return True


def _check_fmucheck_result(folder, m, reference, tolerance, problems, notes):
    """A ``<Model>_cc.csv`` written by fmuCheck, if there is one, against the reference."""
    cc_path = folder / f"{m}_cc.csv"
    if not cc_path.is_file():
        return
    try:
        cc = read_fmucheck_output(cc_path)
        found, worst = _differences(cc.time, {n: cc.column(n) for n in cc.names[1:]}, reference, tolerance,
                                    f"{m}_cc.csv")
    except Exception as exc:
        found, worst = [f"{m}_cc.csv cannot be read: {exc}"], 0.0
    problems += found
    if not found:
        notes.append(f"{m}_cc.csv (fmuCheck's result): {len(cc.time)} rows, max |diff| {worst:.3g}")


def validate_folder(folder, tolerance=TOLERANCE, simulate=True):
    """Check one model folder of a cross-check tree; return a :class:`FolderReport`."""
    from fmpy import read_model_description
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

    folder = Path(folder)
    report = FolderReport(folder)
    problems, notes = report.problems, report.notes
    m = folder.name
    fmu = folder / f"{m}.fmu"
    _check_layout(folder, m, problems)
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
    try:
        experiment = Experiment.read(folder / f"{m}_ref.opt")
    except Exception as exc:
        problems.append(f"{m}_ref.opt: {exc}")
        return report
    variables = {v.name: v for v in md.modelVariables}
    reference = _check_reference(folder, m, experiment, variables, problems)
    if reference is None:
        return report
    table = _check_inputs(folder, m, md, experiment, variables, problems, notes)
    if not experiment.time_grid_is_exact():
        notes.append(f"StepSize {experiment.step_size!r} is not exact in floating point: an importer that adds"
                     " it step by step (fmuCheck) drifts off the rows of the input file and interpolates between"
                     " them, and (k+1)*h - k*h, fmpy's step, differs from h in the last bits")
    _check_fmpy_reads(folder, m, table, reference, problems)
    if simulate and not problems and not _replay(fmu, m, experiment, table, reference, tolerance, report):
        return report
    _check_fmucheck_result(folder, m, reference, tolerance, problems, notes)
    return report


def _fmpy_version():
    import fmpy
    return fmpy.__version__


def validate_tree(out, tolerance=TOLERANCE, simulate=True):
    """Validate every model folder of the cross-check tree under ``out``; return the reports
    (an empty list if there is none: the caller should treat that as a problem)."""
    return [validate_folder(folder, tolerance, simulate) for folder in find_model_folders(out)]
