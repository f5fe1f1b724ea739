"""A co-simulation system as data, checked against its FMUs' model descriptions before anything runs.

Nothing here instantiates an FMU.  Each model description is parsed once per
FMU file per process (:func:`model_description`) and passed down from there.
"""
import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import read_model_description

GAUSS_SEIDEL, JACOBI = "gauss-seidel", "jacobi"
MASTERS = (GAUSS_SEIDEL, JACOBI)


class SystemDescriptionError(Exception):
    """A system description that cannot be simulated (checked before any FMU is instantiated).

    ``key`` names the offending part (``"connections[3]"``, ``"parameters.controller.k1"``, ...), or is None."""

    def __init__(self, message, key=None):
        super().__init__(message)
        self.key = key


@dataclass
class System:
    """A co-simulation system as data.

    ``components`` {name: FMU path}; ``connections`` [("source.output", "target.input")];
    ``parameters`` {component: {variable: value}}, enumerations by item name or value;
    ``order`` the Gauss-Seidel step order (default: that of ``components``); ``record`` the
    ``"component.variable"`` Real variables to record (None: every output).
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


def nest(flat):
    """``{"plant.m2": 1.7}`` -> ``{"plant": {"m2": 1.7}}``."""
    nested = {}
    for name, value in flat.items():
        component, variable = split_name(name)
        nested.setdefault(component, {})[variable] = value
    return nested


def merge_parameters(*layers):
    """Merge {component: {name: value}} dicts, later layers winning."""
    merged = {}
    for layer in layers:
        for component, values in (layer or {}).items():
            merged.setdefault(component, {}).update(values)
    return merged


def check_run(start_time, stop_time, step_size, master=GAUSS_SEIDEL):
    """Check the run settings; raise :class:`SystemDescriptionError` naming the offending one."""
    for name, value in (("start_time", start_time), ("stop_time", stop_time), ("step_size", step_size)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise SystemDescriptionError(f"{name} = {value!r} must be a finite number", name)
    if not step_size > 0:
        raise SystemDescriptionError(f"step_size = {step_size!r} must be > 0", "step_size")
    if not stop_time > start_time:
        raise SystemDescriptionError(f"stop_time = {stop_time!r} must be > start_time = {start_time!r}",
                                     "stop_time")
    if master not in MASTERS:
        raise SystemDescriptionError(f"master = {master!r} must be one of {', '.join(MASTERS)}", "master")


_DESCRIPTIONS = {}


def model_description(path):
    """fmpy's model description of the FMU at ``path``, parsed once per file (and version of it) per process."""
    path = Path(path).resolve()
    stat = path.stat()
    key = (str(path), stat.st_mtime_ns, stat.st_size)
    if key not in _DESCRIPTIONS:
        _DESCRIPTIONS[key] = read_model_description(str(path))
    return _DESCRIPTIONS[key]


def enumeration_value(variable, value):
    """The integer of an Enumeration ``variable``'s item ``value`` (an item name or an integer); None if unknown."""
    if not isinstance(value, str):
        return int(value)
    items = {item.name: int(item.value) for item in variable.declaredType.items}
    return items.get(value)


def enumeration_item(variable, value):
    """The item name of an Enumeration ``variable``'s ``value`` (an item name or an integer)."""
    if isinstance(value, str):
        return value
    return next(item.name for item in variable.declaredType.items if int(item.value) == int(value))


def integer_twin(variables, name):
    """The Integer twin of the Enumeration parameter ``name`` among ``variables`` ({name: variable}), or None.

    ``x_code`` for hosts that cannot set enumerations: 0 leaves the choice to ``x``, k selects item k."""
    twin = variables.get(f"{name}_code")
    if twin is not None and twin.type == "Integer" and twin.causality == "parameter":
        return twin
    return None


def effective_item(variables, values, name):
    """The item name an Enumeration parameter ``name`` takes with ``values`` ({variable: value}) set:
    its Integer twin's if that is set and not 0, else its own, else its start value."""
    variable = variables[name]
    twin = integer_twin(variables, name)
    code = values.get(twin.name, 0) if twin is not None else 0
    if code:
        return enumeration_item(variable, int(code))
    return enumeration_item(variable, values.get(name, int(variable.start)))


def portable_values(values, variables):
    """{variable: value} as ``[(name, type, value)]`` of types Real, Integer or Boolean, which every engine sets.

    An Enumeration becomes its Integer twin set to the item's value (without a twin, an Integer
    on the variable itself); an enumeration and its twin both set give one entry, the twin's
    unless it is 0.  ``variables`` is {name: fmpy model variable} of the component.
    """
    entries = {}
    for name, value in values.items():
        variable = variables[name]
        if variable.type == "Real":
            entries[name] = ("Real", float(value))
        elif variable.type == "Boolean":
            entries[name] = ("Boolean", bool(value))
        elif variable.type == "Enumeration":
            twin = integer_twin(variables, name)
            if twin is None:
                entries[name] = ("Integer", enumeration_value(variable, value))
            elif not values.get(twin.name):
                entries[twin.name] = ("Integer", enumeration_value(variable, value))
        elif value or not (name.endswith("_code") and name[:-len("_code")] in values):
            entries[name] = ("Integer", int(value))
    return [(name, kind, value) for name, (kind, value) in entries.items()]


class ComponentDescription:
    """One component's FMU as its model description says: variables by name."""

    def __init__(self, name, path, key=None):
        self.name = name
        self.path = str(path)
        try:
            self.description = model_description(path)
        except Exception as exc:
            raise SystemDescriptionError(f"component '{name}': cannot read FMU '{path}': {exc}",
                                         key or f"components.{name}") from None
        self.variables = {v.name: v for v in self.description.modelVariables}

    def variable(self, name, key=None):
        try:
            return self.variables[name]
        except KeyError:
            raise SystemDescriptionError(f"component '{self.name}' ({self.path}) has no variable '{name}'"
                                         f"{self._hint(name)}", key) from None

    def _hint(self, name):
        """"; did you mean ...?" with the closest names, else the names by causality."""
        close = [v for v in self.variables if v.split("[")[0] == name.split("[")[0]] or \
            difflib.get_close_matches(name, self.variables, n=3, cutoff=0.7)
        if close:
            return f"; did you mean {', '.join(close)}?"
        groups = {}
        for variable in self.variables.values():
            groups.setdefault(variable.causality, []).append(variable.name.split("[")[0])
        return "; " + "; ".join(f"its {causality}s: {', '.join(dict.fromkeys(names))}"
                                for causality, names in groups.items())


def _a(word):
    return f"a{'n' if word[0] in 'aeiou' else ''} {word}"


def describe(system):
    """{component name: :class:`ComponentDescription`} of ``system``."""
    return {name: ComponentDescription(name, path) for name, path in system.components.items()}


def check_system(system, descriptions=None):
    """Check ``system`` against its FMUs' model descriptions, instantiating nothing; return
    ``(descriptions, recorded names)``.  Raises :class:`SystemDescriptionError` naming the key."""
    components = describe(system) if descriptions is None else descriptions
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
    check_parameters(system.parameters, components)
    return components, _record_names(system, components)


def check_parameters(parameters, descriptions):
    """Check {component: {variable: value}} against the components' variables."""
    for component, values in (parameters or {}).items():
        if component not in descriptions:
            raise SystemDescriptionError(f"parameters for unknown component '{component}';"
                                         f" components are {', '.join(descriptions)}", f"parameters.{component}")
        for name, value in values.items():
            key = f"parameters.{component}.{name}"
            variable = descriptions[component].variable(name, key)
            if variable.causality not in ("parameter", "input"):
                raise SystemDescriptionError(f"{component}.{name} is {_a(variable.causality)};"
                                             " only parameters and inputs can be set", key)
            _check_value(component, name, variable, value, key)
        _check_twins(component, values, descriptions[component].variables)


def _check_twins(component, values, variables):
    """An Enumeration parameter and its Integer twin set to different items is a mistake: say so."""
    for name, value in values.items():
        variable = variables[name]
        twin = integer_twin(variables, name) if variable.type == "Enumeration" else None
        if twin is None or not values.get(twin.name):
            continue
        code = int(values[twin.name])
        items = [int(item.value) for item in variable.declaredType.items]
        if code in items and code != enumeration_value(variable, value):   # (out of range: the FMU says so)
            raise SystemDescriptionError(
                f"{component}.{name} = {value!r} and {component}.{twin.name} = {code}"
                f" ({enumeration_item(variable, code)}) choose different items; {twin.name} (when not 0)"
                " takes precedence: set only one of them", f"parameters.{component}.{twin.name}")


def _check_value(component, name, variable, value, key):
    if variable.type == "Real" and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise SystemDescriptionError(f"{component}.{name} = {value!r}: a number is needed", key)
    if variable.type == "Boolean" and not isinstance(value, bool):
        raise SystemDescriptionError(f"{component}.{name} = {value!r}: true or false is needed", key)
    if variable.type == "Integer" and (isinstance(value, bool) or not isinstance(value, int)
                                       and not (isinstance(value, float) and value.is_integer())):
        raise SystemDescriptionError(f"{component}.{name} = {value!r}: an integer is needed", key)
    if variable.type == "Enumeration":
        if isinstance(value, bool) or not isinstance(value, (str, int, float)) or enumeration_value(variable, value) is None:
            items = ", ".join(item.name for item in variable.declaredType.items)
            raise SystemDescriptionError(f"{component}.{name} = {value!r} is not one of {items}", key)
    if variable.type not in ("Real", "Boolean", "Integer", "Enumeration"):
        raise SystemDescriptionError(f"{component}.{name}: variables of type {variable.type} cannot be set", key)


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
