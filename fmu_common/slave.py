"""The base class of every FMU of the project: variables, checking, state, errors.

A model subclasses :class:`FmuSlave`, declares its variables in ``declare()`` and implements
``compute_initial_outputs()`` and ``step(t, h)``; the FMI side is handled here once.  No exception
reaches pythonfmu's binary (it would crash the host): a failure is logged and the instance enters
the FMI error state.  See docs/design.md ("The FMI plumbing").
"""
import json
import math
import os
import sys
import traceback

from pythonfmu.enums import Fmi2Status
from pythonfmu.fmi2slave import Fmi2Slave

from fmu_common.model_description import build_model_description

INSTANTIATED, INITIALIZATION, STEP, TERMINATED, ERROR = (
    "instantiated", "initialization mode", "step mode", "terminated", "error")
#: in an FMU's resources: {variable: value}, the start values of that copy of the FMU (see
#: fmu_build/start_values.py, which writes it and the same values into modelDescription.xml)
START_VALUES_FILE = "start_values.json"


class FmuError(Exception):
    """A failure already logged through the FMI logger; the instance is in the error state."""


class Interval:
    """A range of real values, each end open or closed; ``None`` means unbounded."""

    __slots__ = ("low", "high", "low_open", "high_open")

    def __init__(self, low=None, high=None, low_open=False, high_open=False):
        self.low, self.high = low, high
        self.low_open, self.high_open = low_open, high_open

    def __contains__(self, x):
        if not math.isfinite(x):
            return False
        if self.low is not None and (x < self.low or (self.low_open and x == self.low)):
            return False
        if self.high is not None and (x > self.high or (self.high_open and x == self.high)):
            return False
        return True

    def __str__(self):
        low = "-inf" if self.low is None else repr(self.low)
        high = "inf" if self.high is None else repr(self.high)
        return (("(" if self.low_open or self.low is None else "[") + low + ", " + high
                + (")" if self.high_open or self.high is None else "]"))


def positive():
    """The interval (0, inf)."""
    return Interval(0.0, None, low_open=True)


def non_negative():
    """The interval [0, inf)."""
    return Interval(0.0, None)


def open_interval(low, high):
    """The interval (low, high)."""
    return Interval(low, high, low_open=True, high_open=True)


def closed_interval(low, high):
    """The interval [low, high]."""
    return Interval(low, high)


class Variable:
    """One FMI scalar variable as declared by a model."""

    __slots__ = ("name", "base_type", "causality", "variability", "value_reference",
                 "declared_type", "description", "start", "valid", "recommended",
                 "enumeration", "group", "index", "initial_dependencies")

    def __init__(self, name, base_type, causality, variability, value_reference, declared_type,
                 description, start, valid, recommended, enumeration, group, index=None):
        self.name = name
        self.base_type = base_type            # "Real", "Integer", "Boolean"
        self.causality = causality            # "parameter", "input", "output"
        self.variability = variability
        self.value_reference = value_reference
        self.declared_type = declared_type    # a key of units.REAL_TYPES, or an enumeration name
        self.description = description
        self.start = start
        self.valid = valid                    # Interval or None (parameters only)
        self.recommended = recommended        # Interval or None: outside it, a warning
        self.enumeration = enumeration        # ((item name, description), ...) for enumerations
        self.group = group                    # vector name without index, e.g. "q" for "q[1]"
        self.index = index                    # 1-based element index in its vector, or None
        # outputs: names of the knowns (inputs, parameters) the value after initialisation
        # depends on, or None for "all knowns" (see FmuSlave.set_initial_dependencies)
        self.initial_dependencies = None


def fmi_entry(call_name, safe_result, allowed_in_error=False):
    """Wrap a method that pythonfmu's binary calls: it never raises.

    On failure the method has logged the error and the instance is in the
    error state; the wrapper returns ``safe_result(*args)`` (of the shape the
    binary expects).  In the error state only getters (``allowed_in_error``),
    fmi2Reset and fmi2FreeInstance are allowed (FMI 2.0, section 4.2.4).
    """
    def decorate(method):
        def entry(self, *args):
            try:
                if self._mode == ERROR and not allowed_in_error:
                    self.fail(f"{call_name} is not allowed: the instance is in the error state;"
                              " only fmi2Reset and fmi2FreeInstance are allowed")
                return method(self, *args)
            except FmuError:
                return safe_result(*args)
            except Exception as exc:  # a bug: report it like any other error, with its trace
                try:
                    self.fail(f"{call_name} failed: {exc!r}\n{traceback.format_exc()}")
                except FmuError:
                    pass
                return safe_result(*args)
        entry.__name__ = method.__name__
        entry.__doc__ = method.__doc__
        return entry
    return decorate


def _none(*args):
    return None


def _false(*args):
    return False


class FmuSlave(Fmi2Slave):
    """Base class of the project's co-simulation slaves (see docs/design.md, "The FMI plumbing")."""

    #: one-line description of the model, written to the model description
    model_description_text = ""
    #: names of instance attributes that are internal state (saved with the FMU state)
    state_attributes = ()
    #: DefaultExperiment of the model description
    default_experiment_values = {"startTime": "0", "stopTime": "10", "stepSize": "0.001"}
    #: set by the build (``fmu_build``): digest of the sources the FMU was built from
    source_digest = "unbuilt"
    #: set by the build: the project version
    project_version = "0"
    #: set by the build: what a self-contained FMU carries and needs (one sentence); "" for a lean FMU
    runtime = ""

    log_categories = {
        "logStatusWarning": "Messages with status fmi2Warning (values outside the recommended range)",
        "logStatusError": "Messages with status fmi2Error (invalid parameters or inputs, calls in the wrong state)",
        "logAll": "All messages",
    }

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu 0.7 inserts the resources folder into sys.path at every fmi2Instantiate;
        # keep one entry, or sys.path (and every later import) grows with each instance.
        if self.resources:
            while sys.path.count(self.resources) > 1:
                sys.path.remove(self.resources)
        self.modelName = type(self).__name__
        self.variables = []                  # in declaration order = ModelVariables order
        self._values = {"Real": [], "Integer": [], "Boolean": []}
        self._by_name = {}
        self._slices = {}                    # vector name -> (base type, start, stop)
        self._mode = INSTANTIATED
        self.time = 0.0
        self.declare()
        self._apply_start_values()
        self._real_input_vrs = [v.value_reference for v in self.variables
                                if v.causality == "input" and v.base_type == "Real"]
        self._settable = {}
        self._update_settable()

    # ---- declaration -------------------------------------------------------------------

    def declare(self):
        """Declare the variables (subclasses call :meth:`parameter`, :meth:`input`, :meth:`output`)."""
        raise NotImplementedError

    def _add(self, name, start, base_type, causality, variability, declared_type, description,
             valid=None, recommended=None, enumeration=None):
        starts = list(start) if isinstance(start, (list, tuple)) else None
        if starts is None:
            self._add_scalar(name, start, base_type, causality, variability, declared_type,
                             description, valid, recommended, enumeration, None)
            return
        values = self._values[base_type]
        first = len(values)
        # declared_type and description may be one for all elements or one per element
        types = declared_type if isinstance(declared_type, (list, tuple)) else [declared_type] * len(starts)
        texts = description if isinstance(description, (list, tuple)) else [description] * len(starts)
        for i, (value, type_i, text) in enumerate(zip(starts, types, texts), start=1):
            self._add_scalar(f"{name}[{i}]", value, base_type, causality, variability,
                             type_i, text.format(i=i), valid, recommended, enumeration, name, i)
        self._slices[name] = (base_type, first, len(values))

    def _add_scalar(self, name, start, base_type, causality, variability, declared_type,
                    description, valid, recommended, enumeration, group, index=None):
        values = self._values[base_type]
        variable = Variable(name, base_type, causality, variability, len(values), declared_type,
                            description, start, valid, recommended, enumeration, group, index)
        values.append(start)
        self.variables.append(variable)
        self._by_name[name] = variable
        if group is None:
            self._slices[name] = (base_type, variable.value_reference, variable.value_reference + 1)

    def parameter(self, name, start, declared_type, description, valid=None, recommended=None):
        """Declare a fixed Real parameter (or a vector of them if ``start`` is a list)."""
        self._add(name, start, "Real", "parameter", "fixed", declared_type, description,
                  valid, recommended)

    def boolean_parameter(self, name, start, description):
        """Declare a fixed Boolean parameter."""
        self._add(name, bool(start), "Boolean", "parameter", "fixed", None, description)

    def integer_parameter(self, name, start, description, valid=None):
        """Declare a fixed Integer parameter; ``valid`` (an :class:`Interval`) becomes its min/max."""
        self._add(name, int(start), "Integer", "parameter", "fixed", None, description, valid)

    def enumeration_parameter(self, name, start, type_name, items, description):
        """Declare a fixed enumeration parameter ``name`` and its Integer twin ``name_code``.

        ``items`` are (name, description), numbered from 1.  ``name_code`` = k selects item k and takes
        precedence; 0, its default, leaves the choice to ``name``.  Read the choice with :meth:`choice`.
        """
        items = tuple(items)
        self._add(name, start, "Integer", "parameter", "fixed", type_name, description
                  + f" (overridden by {name}_code when that is not 0)", enumeration=items)
        codes = ", ".join(f"{k} = {item}" for k, (item, _) in enumerate(items, start=1))
        self.integer_parameter(f"{name}_code", 0,
                               f"Integer form of {name}, for tools that cannot set enumerations: 0 = as {name}"
                               f" says (default), {codes}; a value other than 0 takes precedence over {name}",
                               valid=closed_interval(0, len(items)))

    def choice(self, name):
        """The item number (1, 2, ...) chosen for the enumeration ``name``: its twin ``name_code`` if that
        is not 0, else the enumeration itself (see :meth:`enumeration_parameter`)."""
        code = self.value(f"{name}_code")
        return code if code else self.value(name)

    def input(self, name, start, declared_type, description):
        """Declare a continuous Real input (or a vector of them)."""
        self._add(name, start, "Real", "input", "continuous", declared_type, description)

    def output(self, name, start, declared_type, description, variability="continuous",
               initial_dependencies=None):
        """Declare a Real output (or a vector of them); see :meth:`set_initial_dependencies`."""
        self._add(name, start, "Real", "output", variability, declared_type, description)
        if initial_dependencies is not None:
            self.set_initial_dependencies(name, initial_dependencies)

    def set_initial_dependencies(self, output, knowns):
        """Declare what the output (or vector of outputs) ``output`` depends on after initialisation.

        ``knowns`` name inputs and parameters: a scalar (``"k1"``), a whole vector (``"q"``) or the
        element with the output's own index (``"q_start[{i}]"``).  ``[]``: on none; never declared: on
        every known (the FMI default).  Written as the InitialUnknowns' ``dependencies``.
        """
        targets = [v for v in self.variables if v.name == output or v.group == output]
        if not targets or any(v.causality != "output" for v in targets):
            raise ValueError(f"{output} is not an output of {type(self).__name__}")
        for variable in targets:
            variable.initial_dependencies = tuple(k.replace("{i}", str(variable.index)) if variable.index else k
                                                  for k in knowns)

    def initial_dependency_variables(self, variable):
        """The declared knowns of the output ``variable`` as :class:`Variable` objects (None: all knowns)."""
        if variable.initial_dependencies is None:
            return None
        found = []
        for name in variable.initial_dependencies:
            matches = [v for v in self.variables if v.name == name or (v.group == name and "[" not in name)]
            if not matches:
                raise ValueError(f"{variable.name}: initial dependency {name!r} is not a variable of"
                                 f" {type(self).__name__}")
            for v in matches:
                if v.causality not in ("input", "parameter"):
                    raise ValueError(f"{variable.name}: initial dependency {v.name} is {v.causality},"
                                     " not an input or a parameter")
                if v not in found:
                    found.append(v)
        return sorted(found, key=self.variables.index)

    def _apply_start_values(self):
        """Take the start values of ``resources/start_values.json``, if the FMU has one."""
        path = os.path.join(self.resources, START_VALUES_FILE) if self.resources else None
        if path is None or not os.path.exists(path):
            return
        try:
            with open(path, encoding="utf-8") as file:
                values = json.load(file)
            if not isinstance(values, dict):
                raise ValueError("it must hold one JSON object, {variable: value}")
            for name, value in values.items():
                self._set_start(name, value)
        except Exception as exc:
            # logged now and the instance unusable: every later call fails and names the state
            self.log(f"fmi2Instantiate: cannot use resources/{START_VALUES_FILE}: {exc}", Fmi2Status.error)
            self._mode = ERROR

    def _set_start(self, name, value):
        variable = self._by_name.get(name)
        if variable is None or variable.causality not in ("parameter", "input"):
            raise ValueError(f"{name!r} is not a parameter or an input of {type(self).__name__}")
        kinds = {"Real": (int, float), "Integer": (int,), "Boolean": (bool,)}[variable.base_type]
        if isinstance(value, bool) != (variable.base_type == "Boolean") or not isinstance(value, kinds):
            raise ValueError(f"{name} = {value!r} is not a {variable.base_type} value")
        if variable.base_type == "Real":
            value = float(value)
        variable.start = value
        self._values[variable.base_type][variable.value_reference] = value

    # ---- value access for the models ---------------------------------------------------

    def value(self, name):
        """The current value of the scalar variable ``name``."""
        variable = self._by_name[name]
        return self._values[variable.base_type][variable.value_reference]

    def vector(self, name):
        """The current values of the vector ``name`` (a new list)."""
        base_type, first, stop = self._slices[name]
        return self._values[base_type][first:stop]

    def values_of(self, names):
        """``{name: value}`` for each name: a scalar's value, or a vector's values as a tuple."""
        return {name: self.value(name) if name in self._by_name else tuple(self.vector(name)) for name in names}

    def set_vector(self, name, values):
        """Write the vector ``name``."""
        base_type, first, stop = self._slices[name]
        self._values[base_type][first:stop] = values

    # ---- hooks for the models ----------------------------------------------------------

    def read_parameters(self):
        """Cache the (valid) parameter values the model needs; called when they may have changed."""

    def compute_initial_outputs(self):
        """Set the outputs from parameters and inputs at the start time (all values valid)."""

    def step(self, t, h):
        """Advance the model from t to t + h (inputs held over the step); set the outputs."""
        raise NotImplementedError

    def check_inputs(self):
        """Return a problem string if the inputs cannot be used, else None."""
        reals = self._values["Real"]
        for vr in self._real_input_vrs:
            if not math.isfinite(reals[vr]):
                name = next(v.name for v in self.variables
                            if v.base_type == "Real" and v.value_reference == vr)
                return f"input {name} = {reals[vr]!r} is not finite; inputs must be finite numbers"
        return None

    # ---- errors and logging ------------------------------------------------------------

    def log(self, msg, status=Fmi2Status.ok, category=None, debug=None):
        # pythonfmu hands the message to the host logger as a printf format string.
        super().log(msg.replace("%", "%%"), status, category)

    def fail(self, message):
        """Log ``message`` as an error, enter the FMI error state and raise :class:`FmuError`."""
        self.log(message, Fmi2Status.error)
        self._mode = ERROR
        raise FmuError(message)

    def _guarded(self, call_name, function, *args):
        """Run a model hook; turn any exception of it (a bug) into a logged error."""
        try:
            return function(*args)
        except FmuError:
            raise
        except Exception as exc:
            self.fail(f"{call_name} failed: {exc!r}\n{traceback.format_exc()}")

    def _require_mode(self, call_name, *modes):
        if self._mode not in modes:
            self.fail(f"{call_name} is not allowed in the {self._mode} state"
                      f" (allowed in: {', '.join(modes)})")

    # ---- parameter checking ------------------------------------------------------------

    def parameter_problems(self):
        """Problems with the current parameter values: a list of (is_error, message)."""
        problems = []
        for variable in self.variables:
            if variable.causality != "parameter":
                continue
            value = self._values[variable.base_type][variable.value_reference]
            if variable.enumeration is not None:
                if not 1 <= value <= len(variable.enumeration):
                    allowed = ", ".join(f"{i} ({item})" for i, (item, _) in
                                        enumerate(variable.enumeration, start=1))
                    problems.append((True, f"parameter {variable.name} = {value!r} is invalid;"
                                           f" allowed values: {allowed}"))
            elif variable.valid is not None and value not in variable.valid:
                problems.append((True, f"parameter {variable.name} = {value!r} is out of range;"
                                       f" it must lie in {variable.valid}"))
            elif variable.base_type == "Real" and not math.isfinite(value):   # no range declared: any number
                problems.append((True, f"parameter {variable.name} = {value!r} is not a finite number"))
            elif variable.recommended is not None and value not in variable.recommended:
                problems.append((False, f"parameter {variable.name} = {value!r} is outside the"
                                        f" recommended range {variable.recommended}; running anyway"))
        problems.extend(self.extra_parameter_problems())
        return problems

    def extra_parameter_problems(self):
        """Model-specific checks that involve several parameters: a list of (is_error, message)."""
        return []

    # ---- FMI calls (called by pythonfmu's binary) ---------------------------------------

    def _update_settable(self):
        """Which value references may be set now, per base type."""
        for base_type, values in self._values.items():
            flags = [False] * len(values)
            for variable in self.variables:
                if variable.base_type != base_type:
                    continue
                if variable.causality == "input":
                    flags[variable.value_reference] = self._mode in (INSTANTIATED, INITIALIZATION, STEP)
                elif variable.causality == "parameter":
                    flags[variable.value_reference] = self._mode in (INSTANTIATED, INITIALIZATION)
            self._settable[base_type] = flags

    @fmi_entry("fmi2SetupExperiment", _none)
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._require_mode("fmi2SetupExperiment", INSTANTIATED)
        self.time = float(start_time)

    @fmi_entry("fmi2EnterInitializationMode", _none)
    def enter_initialization_mode(self):
        self._require_mode("fmi2EnterInitializationMode", INSTANTIATED)
        self._mode = INITIALIZATION
        self._update_settable()

    @fmi_entry("fmi2ExitInitializationMode", _none)
    def exit_initialization_mode(self):
        self._require_mode("fmi2ExitInitializationMode", INITIALIZATION)
        problems = self.parameter_problems()
        for is_error, message in problems:
            if not is_error:
                self.log(message, Fmi2Status.warning)
        errors = [message for is_error, message in problems if is_error]
        if errors:
            for message in errors[:-1]:
                self.log(message, Fmi2Status.error)
            self.fail(errors[-1])
        self._guarded("fmi2ExitInitializationMode", self.read_parameters)
        self._guarded("fmi2ExitInitializationMode", self.compute_initial_outputs)
        self._mode = STEP
        self._update_settable()

    @fmi_entry("fmi2DoStep", _false)
    def do_step(self, current_time, step_size):
        if self._mode != STEP:
            self._require_mode("fmi2DoStep", STEP)
        if not (step_size > 0.0 and math.isfinite(step_size)):
            self.fail(f"fmi2DoStep: communicationStepSize = {step_size!r} is invalid;"
                      " it must be a finite number > 0")
        if not math.isfinite(current_time):
            self.fail(f"fmi2DoStep: currentCommunicationPoint = {current_time!r} is not finite")
        problem = self.check_inputs()
        if problem is not None:
            self.fail(f"fmi2DoStep at t = {current_time!r}: {problem}")
        self._guarded("fmi2DoStep", self.step, current_time, step_size)
        self.time = current_time + step_size
        return True

    @fmi_entry("fmi2Terminate", _none)
    def terminate(self):
        self._require_mode("fmi2Terminate", STEP, INITIALIZATION)
        self._mode = TERMINATED

    def _get(self, base_type, call_name, vrs):
        values = self._values[base_type]
        try:
            return [values[vr] for vr in vrs]
        except IndexError:
            self.fail(f"{call_name}: unknown value reference in {list(vrs)};"
                      f" the {base_type} value references of {self.modelName} are 0..{len(values) - 1}")

    def _set(self, base_type, call_name, vrs, new_values, convert):
        values = self._values[base_type]
        settable = self._settable[base_type]
        for vr, value in zip(vrs, new_values):
            if not 0 <= vr < len(values):
                self.fail(f"{call_name}: unknown value reference {vr};"
                          f" the {base_type} value references of {self.modelName} are 0..{len(values) - 1}")
            if not settable[vr]:
                variable = next(v for v in self.variables
                                if v.base_type == base_type and v.value_reference == vr)
                if variable.causality == "parameter":
                    why = "fixed parameters can only be set before fmi2ExitInitializationMode"
                elif variable.causality == "output":
                    why = "outputs cannot be set"
                else:
                    why = f"nothing can be set in the {self._mode} state"
                self.fail(f"{call_name}: cannot set {variable.name} in the {self._mode} state: {why}")
            values[vr] = convert(value)

    @fmi_entry("fmi2GetReal", lambda vrs: [math.nan] * len(vrs), allowed_in_error=True)
    def get_real(self, vrs):
        if self._mode == INITIALIZATION:
            self._refresh_initial_outputs()
        return self._get("Real", "fmi2GetReal", vrs)

    @fmi_entry("fmi2GetInteger", lambda vrs: [0] * len(vrs), allowed_in_error=True)
    def get_integer(self, vrs):
        return self._get("Integer", "fmi2GetInteger", vrs)

    @fmi_entry("fmi2GetBoolean", lambda vrs: [False] * len(vrs), allowed_in_error=True)
    def get_boolean(self, vrs):
        return self._get("Boolean", "fmi2GetBoolean", vrs)

    @fmi_entry("fmi2GetString", lambda vrs: [""] * len(vrs), allowed_in_error=True)
    def get_string(self, vrs):
        if vrs:
            self.fail(f"fmi2GetString: unknown value reference in {list(vrs)}; {self.modelName} has no String variables")
        return []

    @fmi_entry("fmi2SetReal", _none)
    def set_real(self, vrs, values):
        self._set("Real", "fmi2SetReal", vrs, values, float)

    @fmi_entry("fmi2SetInteger", _none)
    def set_integer(self, vrs, values):
        self._set("Integer", "fmi2SetInteger", vrs, values, int)

    @fmi_entry("fmi2SetBoolean", _none)
    def set_boolean(self, vrs, values):
        self._set("Boolean", "fmi2SetBoolean", vrs, values, bool)

    @fmi_entry("fmi2SetString", _none)
    def set_string(self, vrs, values):
        if vrs:
            self.fail(f"fmi2SetString: unknown value reference in {list(vrs)}; {self.modelName} has no String variables")

    def _refresh_initial_outputs(self):
        # In initialisation mode a master may read outputs computed from the parameters and
        # inputs set so far (FMI 2.0, 4.2.4); invalid parameters are reported at exit instead.
        if not any(is_error for is_error, _ in self.parameter_problems()):
            self._guarded("fmi2GetReal", self.read_parameters)
            self._guarded("fmi2GetReal", self.compute_initial_outputs)

    # ---- FMU state ---------------------------------------------------------------------

    @fmi_entry("fmi2GetFMUstate", _none, allowed_in_error=True)
    def _get_fmu_state(self):
        internal = {}
        for name in self.state_attributes:
            value = getattr(self, name)
            internal[name] = list(value) if isinstance(value, (list, tuple)) else value
        return {"values": {k: list(v) for k, v in self._values.items()},
                "mode": self._mode, "time": self.time, "internal": internal}

    @fmi_entry("fmi2SetFMUstate", _none, allowed_in_error=True)
    def _set_fmu_state(self, state):
        if not isinstance(state, dict) or "values" not in state:
            self.fail(f"fmi2SetFMUstate: not an FMU state of {self.modelName}: {state!r:.200}")
        for base_type, values in state["values"].items():
            self._values[base_type][:] = values
        self._mode = state["mode"]
        self.time = state["time"]
        for name, value in state["internal"].items():
            setattr(self, name, list(value) if isinstance(value, list) else value)
        self._update_settable()
        if self._mode in (STEP, TERMINATED):
            self._guarded("fmi2SetFMUstate", self.read_parameters)

    # ---- model description -------------------------------------------------------------

    @staticmethod
    def _fmu_state_to_bytes(state):
        try:
            return json.dumps(state).encode("utf-8")
        except Exception:  # never raise into pythonfmu; fmi2SetFMUstate rejects the empty state
            return b"{}"

    @staticmethod
    def _fmu_state_from_bytes(state):
        # Called on the class, with no instance to log to: a bad buffer becomes a marker
        # that fmi2SetFMUstate then rejects with a logged error.
        try:
            return json.loads(bytes(state).decode("utf-8"))
        except Exception as exc:
            return {"invalid": f"cannot deserialize the FMU state: {exc!r}"}

    def to_xml(self, model_options=None):
        return build_model_description(self)
