"""Scenario files: a co-simulation as a TOML file (components, connections, parameters, run settings).

Everything is checked against the FMUs' model descriptions before any FMU is instantiated; an
error names the file, the line, the key and what is valid.  The format: docs/scenarios.md.
"""
import re
from dataclasses import dataclass, field
from pathlib import Path

import tomllib

from cosim.system import (GAUSS_SEIDEL, System, SystemDescriptionError, check_parameters, check_run, check_system,
                          merge_parameters)

KEYS = ("name", "description", "stop_time", "step_size", "start_time", "master", "order", "record",
        "connections", "unconnected", "components", "parameters")


class ScenarioError(Exception):
    """A scenario file that cannot be used; the message names the file, line and key.

    ``key``: the offending key (``"parameters.plant.m9"``, ``"overrides.controller.k9"``), ``reason``
    the message without file and line, or None.
    """

    def __init__(self, message, key=None, reason=None):
        super().__init__(message)
        self.key, self.reason = key, reason


@dataclass
class Scenario:
    """A loaded, checked scenario."""

    name: str
    path: Path
    system: System
    stop_time: float
    step_size: float
    master: str
    start_time: float = 0.0
    description: str = ""
    #: {(component, variable): where its value was set}: "file, line N (key)", or "override"
    origins: dict = field(default_factory=dict)
    #: inputs neither connected nor listed under ``unconnected``: they stay at their start values
    open_inputs: list = field(default_factory=list)
    #: the file as read (:class:`ScenarioFile`)
    source: "ScenarioFile" = None

    def origin(self, component, variable):
        """Where the scenario set ``component.variable`` (see ``origins``), or None: the FMU's start value."""
        return self.origins.get((component, variable))


@dataclass(frozen=True)
class ScenarioFile:
    """A scenario file read and parsed once: its ``path``, ``text`` and ``data`` (the TOML, not checked)."""

    path: Path
    text: str
    data: dict


def read_scenario(name_or_path, scenario_dirs=()):
    """The :class:`ScenarioFile` of a scenario name or path (see :func:`scenario_path`); raises :class:`ScenarioError`."""
    path = scenario_path(name_or_path, scenario_dirs)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        return ScenarioFile(path, text, tomllib.loads(text))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None


def scenario_names(scenario_dirs):
    """Names of the scenarios (``*.toml``) in ``scenario_dirs``."""
    return sorted(p.stem for d in scenario_dirs for p in Path(d).glob("*.toml"))


def scenario_path(name_or_path, scenario_dirs=()):
    """The file of a scenario name (``"paper"``, looked up in ``scenario_dirs``) or of a path."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.is_file():
        return path
    for directory in scenario_dirs:
        candidate = Path(directory) / f"{name_or_path}.toml"
        if candidate.exists():
            return candidate
    raise ScenarioError(f"no scenario '{name_or_path}': not a file, and not one of the known scenarios"
                        f" ({', '.join(scenario_names(scenario_dirs)) or 'none'})")


def _line_of(text, key, table=None):
    """1-based line number where ``key`` appears (inside ``[table]`` if given), or None."""
    lines = text.splitlines()
    start = 0
    if table:
        header = re.compile(r"^\s*\[\s*" + re.escape(table) + r"\s*\]")
        start = next((i for i, line in enumerate(lines) if header.match(line)), 0)
    pattern = re.compile(r"^\s*\"?" + re.escape(key) + r"\"?\s*=")
    for i in range(start, len(lines)):
        if pattern.match(lines[i]):
            return i + 1
    return None


def _line_of_text(text, *needles):
    """1-based number of the first line (not a comment) that contains every needle, or None."""
    for i, line in enumerate(text.splitlines()):
        if all(needle in line for needle in needles) and not line.lstrip().startswith("#"):
            return i + 1
    return None


def _where(path, text, data, key):
    """``file, line N (key)`` for a dotted/indexed key of the scenario."""
    line = None
    if key:
        head = key.split(".")[0].split("[")[0]
        if key.startswith("connections[") and "]" in key:
            index = int(key[len("connections["):key.index("]")])
            connections = data.get("connections", [])
            if index < len(connections) and connections[index]:
                line = _line_of_text(text, *(f'"{end}"' for end in connections[index]))
        elif key.startswith("record[") and "]" in key:
            index = int(key[len("record["):key.index("]")])
            record = data.get("record", [])
            if index < len(record):
                line = _line_of_text(text, f'"{record[index]}"')
        elif key.startswith("parameters.") and key.count(".") >= 2:
            _, component, name = key.split(".", 2)
            line = _line_of(text, name, f"parameters.{component}")
        elif key.startswith("components."):
            line = _line_of(text, key.split(".", 1)[1], "components")
        elif key.startswith("parameters."):
            line = _line_of_text(text, f"[{key}")
        if line is None:
            line = _line_of(text, head)
    return f"{path}" + (f", line {line}" if line else "") + (f" ({key})" if key else "")


def _resolve_fmu(value, scenario_dir, fmu_dir):
    path = Path(value)
    if path.is_absolute():
        return path
    if path.parent == Path(".") and fmu_dir is not None and (Path(fmu_dir) / path).is_file():
        return Path(fmu_dir) / path
    return scenario_dir / path


def run_settings(source, stop_time=None, step_size=None, master=None, start_time=None):
    """``(start_time, stop_time, step_size, master)`` of the :class:`ScenarioFile` ``source``, the given
    ones replacing the file's, checked (no FMU needed); raises :class:`ScenarioError`, keyed
    ``arguments.<name>`` for a given value that is wrong."""
    data = source.data
    start = data.get("start_time", 0.0) if start_time is None else start_time
    stop = data.get("stop_time", 10.0) if stop_time is None else stop_time
    step = data.get("step_size", 1e-3) if step_size is None else step_size
    algorithm = master or data.get("master", GAUSS_SEIDEL)
    try:
        check_run(start, stop, step, algorithm)
    except SystemDescriptionError as exc:
        given = {"start_time": start_time, "stop_time": stop_time, "step_size": step_size, "master": master}
        if given.get(exc.key) is not None:      # the caller's value, not the file's: no line to blame
            raise ScenarioError(f"{exc} (given for {source.path.name})", f"arguments.{exc.key}", str(exc)) from None
        raise ScenarioError(f"{_where(source.path, source.text, data, exc.key)}: {exc}", exc.key, str(exc)) from None
    return start, stop, step, algorithm


def load_scenario(name_or_path, fmu_dir=None, overrides=None, components=None, stop_time=None,
                  step_size=None, master=None, start_time=None, scenario_dirs=()):
    """Read and check a scenario (a TOML file, a name in ``scenario_dirs``, or a :class:`ScenarioFile`);
    return a :class:`Scenario`.

    ``fmu_dir``: where a bare FMU file name (``"ANSFTSMC.fmu"``) is looked up first (other paths
    are relative to the file); ``overrides`` {component: {variable: value}} over the file's
    parameters; ``components`` {component: FMU file} replacing the file's; ``stop_time``,
    ``step_size``, ``start_time`` [s] and ``master`` replace the file's.  Raises :class:`ScenarioError`.
    """
    source = name_or_path if isinstance(name_or_path, ScenarioFile) else read_scenario(name_or_path, scenario_dirs)
    path, text, data = source.path, source.text, source.data

    def fail(message, key=None):
        raise ScenarioError(f"{_where(path, text, data, key)}: {message}", key, message)

    unknown = [k for k in data if k not in KEYS]
    if unknown:
        fail(f"unknown key '{unknown[0]}'; valid keys are {', '.join(KEYS)}", unknown[0])
    files = data.get("components")
    if not isinstance(files, dict) or not files:
        fail("a [components] table (name = \"file.fmu\") is required", "components")
    for name, value in files.items():
        if not isinstance(value, str):
            fail(f"component '{name}' must be an FMU file name (a string), not {value!r}", f"components.{name}")
    for name in components or {}:
        if name not in files:
            fail(f"cannot replace the FMU of component '{name}': components are {', '.join(files)}", "components")
    files = {**files, **(components or {})}
    resolved = {name: _resolve_fmu(value, path.parent, fmu_dir) for name, value in files.items()}
    for name, fmu in resolved.items():
        if not fmu.is_file():
            known = sorted(p.name for p in Path(fmu_dir).glob("*.fmu")) if fmu_dir and Path(fmu_dir).is_dir() else []
            fail(f"FMU '{files[name]}' of component '{name}' not found (looked for {fmu})"
                 + (f"; the FMUs in {fmu_dir} are {', '.join(known)}" if known else ""), f"components.{name}")

    start, stop, step, algorithm = run_settings(source, stop_time, step_size, master, start_time)
    connections = data.get("connections", [])
    if not isinstance(connections, list):
        fail("connections must be a list of [\"source.output\", \"target.input\"] pairs", "connections")
    for index, connection in enumerate(connections):
        if not (isinstance(connection, list) and len(connection) == 2 and all(isinstance(x, str) for x in connection)):
            fail(f"connection {connection!r} must be a pair [\"source.output\", \"target.input\"]",
                 f"connections[{index}]")
    parameters = data.get("parameters", {})
    if not isinstance(parameters, dict) or not all(isinstance(v, dict) for v in parameters.values()):
        fail("parameters must be tables [parameters.<component>] of name = value", "parameters")
    order = data.get("order")
    record = data.get("record")
    for key, value in (("order", order), ("record", record)):
        if value is not None and not (isinstance(value, list) and all(isinstance(x, str) for x in value)):
            fail(f"{key} must be a list of strings", key)
    unconnected = data.get("unconnected", [])
    if not (isinstance(unconnected, list) and all(isinstance(x, str) for x in unconnected)):
        fail("unconnected must be a list of inputs (\"plant.tau_ext\" for the whole vector)", "unconnected")
    system = System(components=resolved, connections=[tuple(c) for c in connections],
                    parameters=merge_parameters(parameters), order=order, record=record)
    try:
        descriptions, _ = check_system(system)
    except SystemDescriptionError as exc:
        fail(str(exc), exc.key)
    try:
        check_parameters(overrides, descriptions)
    except SystemDescriptionError as exc:
        name = exc.key.split(".", 1)[1] if exc.key else ""
        raise ScenarioError(f"{path}: parameter override {name}: {exc}", f"overrides.{name}", str(exc)) from None
    system.parameters = merge_parameters(parameters, overrides)
    open_inputs = _open_inputs(system, descriptions, unconnected, fail)
    origins = {(c, n): _where(path, text, data, f"parameters.{c}.{n}") for c, values in parameters.items()
               for n in values}
    origins.update({(c, n): "override" for c, values in (overrides or {}).items() for n in values})
    return Scenario(name=data.get("name", path.stem), path=path, system=system, stop_time=float(stop),
                    step_size=float(step), master=algorithm, start_time=float(start),
                    description=data.get("description", ""), origins=origins, open_inputs=open_inputs,
                    source=source)


def _open_inputs(system, descriptions, unconnected, fail):
    """The inputs neither connected nor meant to be left alone (``unconnected``, checked to name inputs)."""
    inputs = [f"{c}.{v.name}" for c, d in descriptions.items() for v in d.variables.values() if v.causality == "input"]
    for index, name in enumerate(unconnected):
        if not any(i == name or i.startswith(name + "[") for i in inputs):
            fail(f"unconnected: {name!r} is not an input (or a vector of inputs) of a component", f"unconnected[{index}]")
    connected = {target for _, target in system.connections}
    return [i for i in inputs if i not in connected
            and not any(i == name or i.startswith(name + "[") for name in unconnected)]
