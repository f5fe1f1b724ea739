"""Native FMI 3.0 FMUs (fmu_build/native, fmi_version=3) against the independent references, their FMI 2.0
twins (the Python FMU and the native one): every output bit for bit (float.hex) step by step and in the
closed paper loop, the same errors and messages (with FMI 3.0's call names), fmpy's validation and
simulate_fmu, a sanitizer build through a C host, and a rebuild from the FMU's own sources."""
import ctypes
import importlib.util
import math
import re
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import (FMU3Slave, fmi3Float64, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback,
                       fmi3ValueReference)
from fmpy.validation import validate_fmu

from ansftsmc.build import build_fmu, model_class
from ansftsmc.paper import paper_system
from cosim import simulate
from cosim.system import split_name
from fmi_helpers import ERROR, OK, Instance
from fmu_build.native.description3 import value_references
from test_native_fmu import drive as drive_fmi2, hexes

MODELS = {name: model_class(name) for name in ("PaperTrajectory", "TwoLinkArm", "ANSFTSMC", "CTC")}
STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal"}
QUIET = {"log": lambda *_: None, "force": True}


pytestmark = pytest.mark.slow   # native FMUs of four models built for both FMI versions, and an ASan one


@pytest.fixture(scope="module")
def fmi3_dir(tmp_path_factory):
    directory = tmp_path_factory.mktemp("fmi3")
    for model in MODELS:
        build_fmu(model, directory, native=True, fmi_version=3, **QUIET)
    return directory


@pytest.fixture(scope="module")
def native_dir(tmp_path_factory):
    directory = tmp_path_factory.mktemp("native2")
    for model in MODELS:
        build_fmu(model, directory, native=True, **QUIET)
    return directory


@pytest.fixture(scope="module")
def python_dir(lean_build):
    return lean_build(*MODELS)      # the session's lean FMUs, shared with test_native_fmu


class Instance3:
    """An instantiated FMI 3.0 FMU on fmpy's FMU3Slave, with the API of fmi_helpers.Instance (FMI 2.0):
    raw statuses, its log ``messages`` [(level, text)]."""

    def __init__(self, path, name="instance", unzipdir=None):
        self._workdir = tempfile.TemporaryDirectory()
        self.description = read_model_description(str(path))
        self.fmu = FMU3Slave(guid=self.description.guid, modelIdentifier=self.description.coSimulation.modelIdentifier,
                             unzipDirectory=unzipdir or extract(str(path), self._workdir.name), instanceName=name)
        self.messages = []
        self.fmu.instantiate(logMessage=self._log)
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.vr = {name: v.valueReference for name, v in self.variables.items()}

    def _log(self, environment, status, category, message):
        self.messages.append((STATUS[status], message.decode("utf-8")))

    def status(self, function, *args):
        try:
            result = getattr(self.fmu, function)(self.fmu.component, *args)
            return int(result) if result is not None else OK
        except FMICallException as exc:
            return exc.status

    def _array(self, ctype, items):
        return (ctype * len(items))(*items)

    def _refs(self, names):
        return self._array(fmi3ValueReference, [self.vr[k] for k in names])

    def set_real(self, values):
        names = list(values)
        return self.status("fmi3SetFloat64", self._refs(names), len(names),
                           self._array(fmi3Float64, [values[k] for k in names]), len(names))

    def get_real(self, names):
        out = (fmi3Float64 * len(names))()
        status = self.status("fmi3GetFloat64", self._refs(names), len(names), out, len(names))
        return status, list(out)

    def set_integer(self, values):
        status = OK
        for name, value in values.items():   # FMI 3.0: an Enumeration is set as an Int64
            kind = "Int64" if self.variables[name].type == "Enumeration" else "Int32"
            ctype = ctypes.c_int64 if kind == "Int64" else ctypes.c_int32
            status = max(status, self.status(f"fmi3Set{kind}", self._refs([name]), 1, self._array(ctype, [value]), 1))
        return status

    def set_boolean(self, values):
        names = list(values)
        return self.status("fmi3SetBoolean", self._refs(names), len(names),
                           self._array(ctypes.c_bool, [bool(values[k]) for k in names]), len(names))

    def enter(self, start_time=0.0):
        return self.status("fmi3EnterInitializationMode", False, 0.0, start_time, False, 0.0)

    def initialize(self, reals=None, integers=None, booleans=None):
        """Enter initialisation, set values, exit; return the status of fmi3ExitInitializationMode."""
        assert self.enter() == OK
        if reals:
            assert self.set_real(reals) == OK
        if integers:
            assert self.set_integer(integers) == OK
        if booleans:
            assert self.set_boolean(booleans) == OK
        return self.status("fmi3ExitInitializationMode")

    def do_step(self, t, h):
        flags = [ctypes.c_bool(True) for _ in range(3)]
        last = fmi3Float64(-1.0)
        status = self.status("fmi3DoStep", t, h, True, *map(ctypes.byref, flags), ctypes.byref(last))
        assert not any(f.value for f in flags), "no event, no termination request, no early return"
        self.last_successful_time = last.value
        return status

    def reset(self):
        return self.status("fmi3Reset")

    def terminate(self):
        return self.status("fmi3Terminate")

    def get_unknown(self):
        return self.status("fmi3GetFloat64", self._array(fmi3ValueReference, [0, 999]), 2, (fmi3Float64 * 2)(), 2)

    def errors(self):
        return [text for level, text in self.messages if level == "Error"]

    def free(self):
        self.fmu.freeInstance()
        self.fmu = None
        self._workdir.cleanup()


class Instance2(Instance):
    """fmi_helpers.Instance (FMI 2.0) with Instance3's names for the calls the sequences below make."""

    def enter(self, start_time=0.0):
        return self.status("fmi2EnterInitializationMode")

    def reset(self):
        return self.status("fmi2Reset")

    def terminate(self):
        return self.status("fmi2Terminate")

    def get_unknown(self):
        return self.status("fmi2GetReal", (ctypes.c_uint32 * 2)(0, 999), 2, (ctypes.c_double * 2)())


def instance(path, **kwargs):
    return (Instance3 if read_model_description(str(path)).fmiVersion.startswith("3") else Instance2)(path, **kwargs)


#: FMI 3.0's names of the calls the messages name, as FMI 2.0 names them
FMI2_NAMES = {"fmi3GetFloat64": "fmi2GetReal", "fmi3SetFloat64": "fmi2SetReal", "fmi3SetInt64": "fmi2SetInteger",
              "fmi3SetInt32": "fmi2SetInteger", "fmi3SetBoolean": "fmi2SetBoolean", "fmi3": "fmi2"}


def as_fmi2(text):
    return re.sub("|".join(FMI2_NAMES), lambda m: FMI2_NAMES[m.group(0)], text)


def first_lines_in_fmi2_words(fmu):
    return [as_fmi2(m.split("\n")[0]) for m in fmu.errors()]


def last_successful_time_is_the_steps_end(fmu, t, h):
    if isinstance(fmu, Instance3):
        assert fmu.last_successful_time == t + h


def drive(path, *args, **kwargs):
    """test_native_fmu's drive on an FMU of either version: the messages' first lines in FMI 2.0's words, and
    fmi3DoStep's last successful time checked."""
    return drive_fmi2(path, *args, open_fmu=instance, errors_of=first_lines_in_fmi2_words,
                      after_step=last_successful_time_is_the_steps_end, **kwargs)


def test_an_fmi3_fmu_carries_the_fmi2_twins_model_c_and_its_build_description(fmi3_dir, native_dir):
    for model in MODELS:
        with zipfile.ZipFile(fmi3_dir / f"{model}.fmu") as fmu3, zipfile.ZipFile(native_dir / f"{model}.fmu") as fmu2:
            names = set(fmu3.namelist())
            assert fmu3.read("sources/model.c") == fmu2.read("sources/model.c")
            build = ElementTree.fromstring(fmu3.read("sources/buildDescription.xml"))
            xml = fmu3.read("modelDescription.xml").decode()
        assert f"binaries/x86_64-linux/{model}.so" in names and not any(n.startswith("binaries/linux64") for n in names)
        # FMI 3.0: the importer supplies the FMI headers; the sources are listed in buildDescription.xml
        assert not any(n.startswith("sources/fmi3") for n in names) and "<SourceFiles" not in xml
        files = [f.get("name") for f in build.iter("SourceFile")]
        assert files == ["model.c", "native_fmi3.c", "native_rt.c"] and all(f"sources/{f}" in names for f in files)
        assert build.find("BuildConfiguration").get("modelIdentifier") == model
        assert "-ffp-contract=off" in build.find(".//SourceFileSet").get("compilerOptions")
        assert validate_fmu(str(fmi3_dir / f"{model}.fmu")) == [], model


def test_the_model_description_is_the_fmi2_twins_in_fmi3_form(fmi3_dir, native_dir):
    for model, cls in MODELS.items():
        three, two = (read_model_description(str(d / f"{model}.fmu")) for d in (fmi3_dir, native_dir))
        assert three.fmiVersion == "3.0" and three.guid == two.guid   # one build of the same model.c
        cs = three.coSimulation
        assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and not cs.hasEventMode   # fmpy's spelling
        time, *variables = three.modelVariables
        assert (time.name, time.causality, time.type, time.start) == ("time", "independent", "Float64", None)
        references, time_reference = value_references(cls(instance_name="x"))
        assert time.valueReference == time_reference
        assert [v.name for v in variables] == [v.name for v in two.modelVariables]
        types = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Enumeration", "Boolean": "Boolean"}
        keys = ("causality", "variability", "initial", "start", "min", "max", "unit", "displayUnit", "description")
        for v3, v2 in zip(variables, two.modelVariables):
            assert v3.type == types[v2.type] and v3.valueReference == references[v2.name]
            assert [str(getattr(v3, k)) for k in keys] == [str(getattr(v2, k)) for k in keys], v2.name
            assert (v3.declaredType and v3.declaredType.name) == (v2.declaredType and v2.declaredType.name)
            if v2.type == "Real":
                assert v3.valueReference == v2.valueReference      # the Float64 references are FMI 2.0's
        assert len({v.valueReference for v in three.modelVariables}) == len(three.modelVariables)
        # the same outputs and initial dependencies, by value reference instead of index
        by_name = {v.name: v for v in three.modelVariables}
        for u3, u2 in zip(three.initialUnknowns, two.initialUnknowns):
            assert u3.variable.name == u2.variable.name
            assert (None if u2.dependencies is None else sorted(d.name for d in u2.dependencies)) == \
                (None if u3.dependencies is None else sorted(d.name for d in u3.dependencies))
        assert [u.variable.name for u in three.outputs] == [u.variable.name for u in two.outputs]
        assert all(by_name[u.variable.name].causality == "output" for u in three.outputs)
        units3 = {u.name: ([(d.name, d.factor) for d in u.displayUnits]) for u in three.unitDefinitions}
        units2 = {u.name: ([(d.name, d.factor) for d in u.displayUnits]) for u in two.unitDefinitions}
        assert {k: v for k, v in units3.items() if k in units2} == units2
        enumerations = [(t.name, [(i.name, i.value) for i in t.items]) for t in three.typeDefinitions if t.items]
        assert enumerations == [(t.name, [(i.name, i.value) for i in t.items]) for t in two.typeDefinitions if t.items]


CASES = [
    ("PaperTrajectory", {}, {}, {}, {}),
    ("TwoLinkArm", {"tau[1]": 40.0, "tau[2]": 20.0, "tau_ext[1]": 1.0, "tau_ext[2]": 1.0}, {}, {}, {}),
    ("TwoLinkArm", {"tau[1]": 10.0, "tau[2]": 10.0}, {"max_internal_step": 3e-4, "m2": 2.0, "q_start[1]": -0.3},
     {}, {"disturbance": False}),
    ("ANSFTSMC", {"q[1]": 2.0, "q[2]": 2.0, "dq[1]": 3.0, "dq[2]": 3.0, "q_ref[1]": 2.0, "q_ref[2]": 2.0,
                  "dq_ref[1]": 1.0, "dq_ref[2]": 1.0, "ddq_ref[1]": 1.0, "ddq_ref[2]": 1.0}, {}, {}, {}),
    ("ANSFTSMC", {"q[1]": 2.0, "q[2]": 2.0, "dq[1]": 3.0, "dq[2]": 3.0}, {"epsilon": 0.3, "k1": 3.0, "tau_max": 20.0},
     {"switching": 2}, {"limit_torque": True}),
    ("ANSFTSMC", {"q[1]": 1.0, "dq[2]": 1.0}, {"tau_max": 5.0}, {"switching_code": 2}, {"limit_torque": True}),
    ("CTC", {"q[1]": 2.0, "q[2]": 2.0, "dq[1]": 3.0, "dq[2]": 3.0, "ddq_ref[1]": 1.0}, {"Kp[1]": 50.0}, {}, {}),
]


@pytest.mark.parametrize("model, inputs, parameters, integers, booleans", CASES)
def test_an_fmi3_fmu_steps_as_its_fmi2_twins_to_the_bit(fmi3_dir, native_dir, python_dir, model, inputs, parameters,
                                                       integers, booleans):
    outputs = [v.name for v in MODELS[model](instance_name="x").variables if v.causality == "output"]
    python, native, fmi3 = (drive(d / f"{model}.fmu", outputs, inputs, parameters, 300, seed=11, integers=integers,
                                  booleans=booleans) for d in (python_dir, native_dir, fmi3_dir))
    assert len(fmi3) >= 301 and fmi3 == native == python


def test_a_failing_step_fails_alike(fmi3_dir, native_dir, python_dir):
    # huge torques: the arm's state overflows; every FMU fails at the same step with the same message
    runs = [drive(d / "TwoLinkArm.fmu", ["q[1]", "q[2]"], {"tau[1]": 1e300, "tau[2]": 1e300}, {"m2": 1e-6, "J2": 1e-9},
                  50, seed=3) for d in (python_dir, native_dir, fmi3_dir)]
    assert runs[0][-2][0] == ERROR and runs[0][:-1] == runs[1][:-1] == runs[2][:-1]
    assert [m.split("\n")[0] for m in runs[0][-1]] == runs[1][-1] == runs[2][-1]


def gauss_seidel(system, fmu_dir, parameters, stop_time=10.0, h=1e-3):
    """cosim's Gauss-Seidel master (cosim/master.py, initial exchange) over FMI 3.0 FMUs: each component's inputs
    from the current outputs right before it steps, in the scenario's order; every output after every step."""
    components = {name: Instance3(fmu_dir / Path(path).name, name=name) for name, path in system.components.items()}
    order = [components[name] for name in system.step_order()]
    inbound = {name: [] for name in components}
    for source, target in system.connections:
        (sc, sv), (tc, tv) = split_name(source), split_name(target)
        inbound[tc].append((components[sc], sv, tv))
    recorded = [(name, v.name) for name, c in components.items() for v in c.description.modelVariables
                if v.causality == "output"]

    def exchange(component):
        for source, sv, tv in inbound[component.fmu.instanceName]:
            status, (value,) = source.get_real([sv])
            assert status == OK and component.set_real({tv: value}) == OK

    def row(t):
        return [t] + [components[c].get_real([v])[1][0] for c, v in recorded]

    try:
        for component in order:
            assert component.enter() == OK
            for name, value in parameters.get(component.fmu.instanceName, {}).items():
                setter = component.set_integer if isinstance(value, int) else component.set_real
                assert setter({name: value}) == OK
        for component in order:
            exchange(component)
            assert component.status("fmi3ExitInitializationMode") == OK
        rows = [row(0.0)]
        n = math.ceil(stop_time / h - 1e-9)
        for k in range(n):
            t = k * h
            step = min(h, stop_time - t) if k == n - 1 else h   # the last step ends at stop_time, as cosim's
            for component in order:
                exchange(component)
                assert component.do_step(t, step) == OK
            rows.append(row(t + step))
    finally:
        for component in components.values():
            component.free()
    return ["time"] + [f"{c}.{v}" for c, v in recorded], np.array(rows)


@pytest.mark.parametrize("switching", [1, 2])
def test_the_closed_paper_loop_of_fmi3_fmus_is_the_fmi2_loop_to_the_bit(fmi3_dir, native_dir, switching):
    parameters = {"controller": {"switching": switching}}
    fmi2 = simulate(paper_system(native_dir, parameters=parameters), stop_time=10.0, step_size=1e-3)
    names, fmi3 = gauss_seidel(paper_system(native_dir), fmi3_dir, parameters)   # its FMUs' FMI 3.0 twins
    assert len(fmi2) == 10001 == len(fmi3) and set(names) == set(fmi2.dtype.names)
    for column, name in enumerate(names):
        assert np.array_equal(fmi2[name].view(np.uint64), fmi3[:, column].view(np.uint64)), name


@pytest.mark.parametrize("model, start_values, took", [
    ("TwoLinkArm", {"m2": 2.0}, lambda r: np.any(r["q[1]"] != r["q[1]"][0])),
    # the start values reach the FMU (Int64 for the enumeration, Boolean, Float64): the torque saturates at 5
    ("ANSFTSMC", {"switching": 2, "limit_torque": True, "tau_max": 5.0, "q[1]": 1.0},
     lambda r: set(np.abs(r["tau[1]"])) == {5.0})])
def test_fmpy_simulates_an_fmi3_fmu_as_its_fmi2_twin(fmi3_dir, native_dir, model, start_values, took):
    three, two = (simulate_fmu(str(d / f"{model}.fmu"), stop_time=0.5, output_interval=1e-3, start_values=start_values)
                  for d in (fmi3_dir, native_dir))
    assert len(three) == 501 and three.dtype.names == two.dtype.names
    for name in two.dtype.names:
        assert np.array_equal(three[name].view(np.uint64), two[name].view(np.uint64)), name
    assert took(three)


def messages_of(path, calls):
    """(statuses, error and warning messages in FMI 2.0's call names) of a sequence of calls on a new instance."""
    fmu = instance(path)
    try:
        statuses = [call(fmu) for call in calls]
        return statuses, [as_fmi2(text.split("\n")[0]) for level, text in fmu.messages if level in ("Error", "Warning")]
    finally:
        fmu.free()


ERROR_SEQUENCES = {
    "ANSFTSMC": [
        # a parameter out of range, one outside its recommended range, an enumeration out of range
        [lambda i: i.initialize({"gamma": 1.5, "k1": 7.0, "b_hat_start[2]": -1.0}, {"switching": 3}),
         lambda i: i.do_step(0.0, 1e-3), lambda i: i.get_real(["tau[1]"])[0]],
        # only a warning
        [lambda i: i.initialize({"k1": 7.0}), lambda i: i.do_step(0.0, 1e-3)],
        # out of order; then a bad step size, a non-finite input
        [lambda i: i.do_step(0.0, 1e-3), lambda i: i.reset(), lambda i: i.initialize(),
         lambda i: i.set_real({"k1": 1.0}), lambda i: i.reset(), lambda i: i.initialize(),
         lambda i: i.do_step(0.0, -1.0), lambda i: i.reset(), lambda i: i.initialize(),
         lambda i: i.set_real({"q[1]": float("inf")}), lambda i: i.do_step(0.0, 1e-3)],
        # an output cannot be set; terminate in the error state
        [lambda i: i.set_real({"tau[1]": 1.0}), lambda i: i.terminate(), lambda i: i.reset(), lambda i: i.terminate()],
        # an Integer parameter out of its range, set twice over; entering initialisation twice
        [lambda i: i.enter(), lambda i: i.set_integer({"switching_code": 5}), lambda i: i.enter(),
         lambda i: i.reset(), lambda i: i.initialize(integers={"switching_code": -1})],
    ],
    "TwoLinkArm": [
        [lambda i: i.initialize({"max_internal_step": 1e-9}), lambda i: i.do_step(0.0, 1.0)],
        [lambda i: i.initialize({"max_internal_step": 0.0})],
        [lambda i: i.initialize(booleans={"disturbance": False}), lambda i: i.set_boolean({"disturbance": True})],
    ],
}


@pytest.mark.parametrize("model, k", [(m, k) for m, seqs in ERROR_SEQUENCES.items() for k in range(len(seqs))])
def test_errors_and_warnings_are_the_fmi2_twins(fmi3_dir, native_dir, python_dir, model, k):
    calls = ERROR_SEQUENCES[model][k]
    python, native, fmi3 = (messages_of(d / f"{model}.fmu", calls) for d in (python_dir, native_dir, fmi3_dir))
    assert fmi3 == native == python
    assert fmi3[1], "the sequence logs"


def test_the_fmi3_messages_name_fmi3_calls_and_value_references(fmi3_dir):
    fmu = Instance3(fmi3_dir / "ANSFTSMC.fmu")
    try:
        assert fmu.initialize({"gamma": 1.5}) == ERROR
        assert fmu.do_step(0.0, 1e-3) == ERROR
        assert fmu.reset() == OK and fmu.get_unknown() == ERROR
        assert fmu.reset() == OK and fmu.set_integer({"switching": 1 << 40}) == ERROR
        assert fmu.reset() == OK and fmu.status("fmi3SetFloat64", (fmi3ValueReference * 1)(fmu.vr["time"]), 1,
                                                (fmi3Float64 * 1)(1.0), 1) == ERROR
        assert fmu.reset() == OK and fmu.status("fmi3GetInt32", (fmi3ValueReference * 1)(fmu.vr["switching"]), 1,
                                                (ctypes.c_int32 * 1)(), 1) == ERROR
        assert fmu.reset() == OK and fmu.status("fmi3EnterEventMode") == ERROR
        assert fmu.reset() == OK and fmu.status("fmi3GetFloat32", (fmi3ValueReference * 1)(0), 1,
                                                (ctypes.c_float * 1)(), 1) == ERROR
        assert fmu.reset() == OK and fmu.status("fmi3GetString", (fmi3ValueReference * 0)(), 0,
                                                (ctypes.c_char_p * 1)(), 0) == OK
    finally:
        fmu.free()
    errors = fmu.errors()
    n_real = fmu.vr["time"]
    assert errors == [
        "parameter gamma = 1.5 is out of range; it must lie in (0.0, 1.0)",
        "fmi3DoStep is not allowed: the instance is in the error state; only fmi3Reset and fmi3FreeInstance are allowed",
        f"fmi3GetFloat64: unknown value reference in [0, 999]; the Float64 value references of ANSFTSMC are 0..{n_real}",
        "fmi3SetInt64: switching = 1099511627776 is out of the range of a 32-bit integer",
        "fmi3SetFloat64: cannot set time in the instantiated state: the independent variable cannot be set",
        f"fmi3GetInt32: unknown value reference in [{fmu.vr['switching']}]; the Int32 value references of ANSFTSMC"
        f" are {fmu.vr['switching_code']}",
        "fmi3EnterEventMode: not supported: this FMU has no event mode (hasEventMode = false)",
        "fmi3GetFloat32: unknown value reference in [0]; ANSFTSMC has no Float32 variables",
    ]


def test_state_serialisation_round_trips_and_time_is_the_independent_variable(fmi3_dir, native_dir):
    fmu = Instance3(fmi3_dir / "TwoLinkArm.fmu")
    try:
        assert fmu.initialize({"m2": 2.0}) == OK
        for k in range(100):
            assert fmu.set_real({"tau[1]": 5.0, "tau[2]": -3.0}) == OK and fmu.do_step(k * 1e-3, 1e-3) == OK
        state = fmu.fmu.getFMUState()
        data = fmu.fmu.serializeFMUState(state)
        later = [fmu.do_step((100 + k) * 1e-3, 1e-3) for k in range(50)]
        after = fmu.get_real(["q[1]", "q[2]", "time"])[1]
        fmu.fmu.setFMUState(fmu.fmu.deserializeFMUState(data))
        assert fmu.get_real(["time"])[1] == [100 * 1e-3 - 1e-3 + 1e-3]   # the state's time, t + h of step 100
        again = [fmu.do_step((100 + k) * 1e-3, 1e-3) for k in range(50)]
        assert later == again == [OK] * 50 and hexes(fmu.get_real(["q[1]", "q[2]", "time"])[1]) == hexes(after)
        fmu.fmu.freeFMUState(state)
    finally:
        fmu.free()


def test_free_twice_a_foreign_handle_and_null_do_not_crash(fmi3_dir):
    fmu = Instance3(fmi3_dir / "PaperTrajectory.fmu")
    library = fmu.fmu.dll
    component = ctypes.c_void_p(fmu.fmu.component)
    library.fmi3FreeInstance(component)
    library.fmi3FreeInstance(component)                            # freed already: nothing
    library.fmi3FreeInstance(None)
    flag, last = ctypes.c_bool(), ctypes.c_double()
    library.fmi3DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool] + \
        [ctypes.c_void_p] * 4
    pointers = [ctypes.byref(flag)] * 3 + [ctypes.byref(last)]
    assert library.fmi3DoStep(component, 0.0, 1e-3, True, *pointers) == ERROR      # refused, not read
    assert library.fmi3DoStep(None, 0.0, 1e-3, True, *pointers) == ERROR
    assert library.fmi3Terminate(ctypes.c_void_p(12345)) == ERROR
    assert library.fmi3Reset(None) == ERROR
    fmu._workdir.cleanup()


def test_a_wrong_token_event_mode_and_model_exchange_are_refused_with_a_message(fmi3_dir):
    path = fmi3_dir / "CTC.fmu"
    description = read_model_description(str(path))
    messages = []
    with tempfile.TemporaryDirectory() as workdir:
        fmu = FMU3Slave(guid=description.guid, modelIdentifier="CTC", unzipDirectory=extract(str(path), workdir))
        log = fmi3LogMessageCallback(lambda env, status, category, text: messages.append((status, text.decode())))
        for token, event_mode in (("{nope}", False), (description.guid, True)):
            assert not fmu.dll.fmi3InstantiateCoSimulation(b"x", token.encode(), b"", False, False, event_mode, False,
                                                           None, 0, None, log, fmi3IntermediateUpdateCallback())
        assert not fmu.dll.fmi3InstantiateModelExchange(b"x", description.guid.encode(), b"", False, False, None, log)
        fmu.freeLibrary()
    assert [status for status, _ in messages] == [ERROR] * 3
    assert messages[0][1].startswith('fmi3InstantiateCoSimulation: instantiationToken "{nope}" is not this FMU')
    assert messages[1][1] == ("fmi3InstantiateCoSimulation: eventModeUsed must be fmi3False: this FMU has no event mode"
                              " (hasEventMode = false)")
    assert messages[2][1] == "fmi3InstantiateModelExchange: not supported: this FMU has no Model Exchange interface"


def test_the_sequences_pass_under_address_and_undefined_sanitizers(tmp_path):
    """tests/c_host/native_fmu3_host.c drives an ASan/UBSan build through init errors, out-of-order calls,
    steps, FMU state and serialisation, unsupported calls, and frees twice."""
    from fmu_build.native.compiler import compiler

    sanitize = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=all")
    path = build_fmu("ANSFTSMC", tmp_path, native=True, extra_cflags=sanitize, fmi_version=3, log=lambda *_: None)
    unzipped = tmp_path / "unzipped"
    with zipfile.ZipFile(path) as archive:
        archive.extractall(unzipped)
    description = read_model_description(str(unzipped))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    headers = Path(importlib.util.find_spec("fmpy").origin).parent / "c-code"
    host = tmp_path / "host"
    source = Path(__file__).parent / "c_host" / "native_fmu3_host.c"
    subprocess.run([compiler(), "-std=c99", "-Wall", "-Werror", *sanitize, f"-I{headers}", "-o", str(host), str(source),
                    "-ldl"], check=True)
    arguments = [str(vr[name]) for name in ("gamma", "switching", "limit_torque", "time")]
    result = subprocess.run([str(host), str(unzipped / "binaries/x86_64-linux/ANSFTSMC.so"), description.guid,
                             *arguments], capture_output=True, text=True, timeout=120,
                            env={"ASAN_OPTIONS": "detect_leaks=1", "PATH": "/usr/bin:/bin"})
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "runtime error" not in result.stderr and "AddressSanitizer" not in result.stderr
    assert "gamma = 1.5 is out of range" in result.stdout and "steps: 2000" in result.stdout
    assert "parameter switching = 3 is invalid" in result.stdout


def test_the_fmu_builds_from_its_sources_with_fmpy_to_the_same_bits(fmi3_dir, tmp_path):
    """fmpy.build reads sources/buildDescription.xml (FMI 3.0): strip the binary, rebuild it with the build
    description's compiler options and library, and the rebuilt FMU steps as the original to the bit."""
    from fmpy.build import build_platform_binary

    unzipped = tmp_path / "ANSFTSMC"
    with zipfile.ZipFile(fmi3_dir / "ANSFTSMC.fmu") as archive:
        archive.extractall(unzipped)
    shutil.rmtree(unzipped / "binaries")
    build = ElementTree.parse(unzipped / "sources" / "buildDescription.xml").getroot()
    files = build.find(".//SourceFileSet")
    libraries = " ".join(f"-l{library.get('name')}" for library in build.iter("Library"))
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzipped, tmp_path / "cmake", cmake_options={
        "CMAKE_C_FLAGS:STRING": files.get("compilerOptions"), "CMAKE_C_STANDARD_LIBRARIES:STRING": libraries})
    assert (unzipped / "binaries" / "x86_64-linux" / "ANSFTSMC.so").exists()
    rebuilt = tmp_path / "rebuilt.fmu"
    shutil.make_archive(str(rebuilt.with_suffix("")), "zip", unzipped)
    rebuilt.with_suffix(".zip").rename(rebuilt)
    case = CASES[4]
    outputs = [v.name for v in MODELS["ANSFTSMC"](instance_name="x").variables if v.causality == "output"]
    runs = [drive(path, outputs, case[1], case[2], 300, seed=5, integers=case[3], booleans=case[4])
            for path in (fmi3_dir / "ANSFTSMC.fmu", rebuilt)]
    assert len(runs[0]) == 301 and runs[0] == runs[1]
