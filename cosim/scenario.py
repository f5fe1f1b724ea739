"""Scenario files: a co-simulation as a TOML file (components, connections, parameters, run settings).

Example (the shipped ``cosim/scenarios/paper.toml`` is the full one)::

    name = "mine"
    stop_time = 5.0
    step_size = 0.001
    master = "gauss-seidel"                   # or "jacobi"
    order = ["controller", "plant", "reference"]
    record = ["plant.q[1]", "controller.tau[1]"]   # optional; default every output
    connections = [["plant.q[1]", "controller.q[1]"], ...]

    [components]
    controller = "ANSFTSMC.fmu"               # a project FMU: taken from the build folder
    plant = "models/MyArm.fmu"                # any other path: relative to this file

    [parameters.controller]
    switching = "tanh"

Everything is checked against the FMUs' model descriptions before any FMU is
instantiated; an error names the file, the line and key, and what is valid.
"""
import math
import re
from dataclasses import dataclass
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib

from cosim.master import GAUSS_SEIDEL, JACOBI, System, SystemDescriptionError, check_system, merge_parameters

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"
KEYS = ("name", "description", "stop_time", "step_size", "start_time", "master", "order", "record",
        "connections", "components", "parameters")


class ScenarioError(Exception):
    """A scenario file that cannot be used; the message names the file, line and key."""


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


def builtin_scenarios():
    """Names of the scenarios shipped with the project."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def scenario_path(name_or_path):
    """The file of a shipped scenario name (``"paper"``) or of a path."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        return path
    candidate = SCENARIO_DIR / f"{name_or_path}.toml"
    if candidate.exists():
        return candidate
    raise ScenarioError(f"no scenario '{name_or_path}': not a file, and not one of the shipped scenarios"
                        f" ({', '.join(builtin_scenarios())})")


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


def _resolve_fmu(value, scenario_dir, build_dir):
    path = Path(value)
    if path.is_absolute():
        return path
    if path.parent == Path(".") and build_dir is not None:
        from cosim.build import MODELS
        if path.suffix == ".fmu" and path.stem in MODELS:
            return Path(build_dir) / path.name
    return scenario_dir / path


def load_scenario(name_or_path, build_dir=None, overrides=None, controller=None, stop_time=None,
                  step_size=None, master=None):
    """Read and check a scenario; return a :class:`Scenario`.

    Parameters
    ----------
    name_or_path : str or path
        A shipped scenario name (``"paper"``) or a TOML file.
    build_dir : path, optional
        Folder of the project's FMUs (for components named like ``"ANSFTSMC.fmu"``).
    overrides : dict, optional
        {component: {variable: value}} applied over the file's parameters.
    controller : str, optional
        Replace the FMU of the component ``controller`` by ``<controller>.fmu``.
    stop_time, step_size : float, optional
        Replace the file's values [s].
    master : str, optional
        Replace the file's master (``"gauss-seidel"`` or ``"jacobi"``).
    """
    path = scenario_path(name_or_path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None

    def fail(message, key=None):
        raise ScenarioError(f"{_where(path, text, data, key)}: {message}")

    unknown = [k for k in data if k not in KEYS]
    if unknown:
        fail(f"unknown key '{unknown[0]}'; valid keys are {', '.join(KEYS)}", unknown[0])
    components = data.get("components")
    if not isinstance(components, dict) or not components:
        fail("a [components] table (name = \"file.fmu\") is required", "components")
    for name, value in components.items():
        if not isinstance(value, str):
            fail(f"component '{name}' must be an FMU file name (a string), not {value!r}", f"components.{name}")
    if controller is not None:
        if "controller" not in components:
            fail(f"--controller needs a component named 'controller'; components are {', '.join(components)}",
                 "components")
        components = dict(components, controller=f"{controller}.fmu")
    resolved = {name: _resolve_fmu(value, path.parent, build_dir) for name, value in components.items()}
    for name, fmu in resolved.items():
        if not fmu.is_file():
            from cosim.build import MODELS
            fail(f"FMU '{components[name]}' of component '{name}' not found (looked for {fmu});"
                 f" project FMUs are {', '.join(m + '.fmu' for m in MODELS)}", f"components.{name}")

    def number(key, default, positive=True):
        value = data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                or (positive and value <= 0):
            fail(f"{key} = {value!r} must be a finite number{' > 0' if positive else ''}", key)
        return float(value)

    start = number("start_time", 0.0, positive=False)
    stop = float(stop_time) if stop_time is not None else number("stop_time", 10.0)
    step = float(step_size) if step_size is not None else number("step_size", 1e-3)
    if stop <= start:
        fail(f"stop_time = {stop!r} must be > start_time = {start!r}", "stop_time")
    algorithm = master or data.get("master", GAUSS_SEIDEL)
    if algorithm not in (GAUSS_SEIDEL, JACOBI):
        fail(f"master = {algorithm!r} must be \"{GAUSS_SEIDEL}\" or \"{JACOBI}\"", "master")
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
    system = System(components=resolved, connections=[tuple(c) for c in connections],
                    parameters=merge_parameters(parameters, overrides), order=order, record=record)
    try:
        check_system(system)
    except SystemDescriptionError as exc:
        key = exc.key
        if key and key.startswith("parameters.") and overrides:
            _, component, *rest = key.split(".", 2)
            if rest and rest[0] in (overrides.get(component) or {}):
                raise ScenarioError(f"--set {component}.{rest[0]}: {exc}") from None
        fail(str(exc), key)
    return Scenario(name=data.get("name", path.stem), path=path, system=system, stop_time=stop, step_size=step,
                    master=algorithm, start_time=start, description=data.get("description", ""))
