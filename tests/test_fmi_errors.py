"""Bad input gets fmi2Error (or a warning) and a logged message naming the value and the range."""
import ctypes
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest
from fmpy import read_model_description

from fmi_helpers import ERROR, OK, WARNING, Instance


@pytest.mark.parametrize("fmu, name, value, expected", [
    ("ANSFTSMC", "a", 1.0, "parameter a = 1.0 is out of range; it must lie in (1.0, inf)"),
    ("ANSFTSMC", "a", 0.5, "parameter a = 0.5 is out of range; it must lie in (1.0, inf)"),
    ("ANSFTSMC", "gamma", 1.0, "parameter gamma = 1.0 is out of range; it must lie in (0.0, 1.0)"),
    ("ANSFTSMC", "gamma", 0.0, "parameter gamma = 0.0 is out of range; it must lie in (0.0, 1.0)"),
    ("ANSFTSMC", "k1", -2.5, "parameter k1 = -2.5 is out of range; it must lie in (0.0, inf)"),
    ("ANSFTSMC", "lambda2", 0.0, "parameter lambda2 = 0.0 is out of range; it must lie in (0.0, inf)"),
    ("ANSFTSMC", "eta", math.nan, "parameter eta = nan is out of range; it must lie in (0.0, inf)"),
    ("ANSFTSMC", "m", math.inf, "parameter m = inf is out of range; it must lie in (0.0, inf)"),
    ("ANSFTSMC", "b_hat_start[2]", 0.0, "parameter b_hat_start[2] = 0.0 is out of range; it must lie in (0.0, inf)"),
    ("ANSFTSMC", "epsilon", 0.0, "parameter epsilon = 0.0 is out of range; it must lie in (0.0, inf)"),
    ("ANSFTSMC", "m2", -1.2, "parameter m2 = -1.2 is out of range; it must lie in (0.0, inf)"),
    ("TwoLinkArm", "l1", 0.0, "parameter l1 = 0.0 is out of range; it must lie in (0.0, inf)"),
    ("TwoLinkArm", "m1", -0.5, "parameter m1 = -0.5 is out of range; it must lie in (0.0, inf)"),
    ("TwoLinkArm", "J2", 0.0, "parameter J2 = 0.0 is out of range; it must lie in (0.0, inf)"),
    ("TwoLinkArm", "max_internal_step", 0.0,
     "parameter max_internal_step = 0.0 is out of range; it must lie in (0.0, inf)"),
])
def test_bad_parameter_fails_initialisation_with_error(fmu_dir, fmu, name, value, expected):
    instance = Instance(fmu_dir / f"{fmu}.fmu")
    assert instance.initialize({name: value}) == ERROR
    assert instance.errors() == [expected]
    # the instance is now in the error state: stepping is refused, with a message
    assert instance.do_step(0.0, 1e-3) == ERROR
    assert "error state" in instance.errors()[-1]
    instance.free()
    # and a fresh instance in the same process works
    fresh = Instance(fmu_dir / f"{fmu}.fmu")
    assert fresh.initialize() == OK and fresh.do_step(0.0, 1e-3) == OK
    fresh.free()


def test_a_real_parameter_without_a_range_must_still_be_a_finite_number(fmu_dir):
    checked = []
    for fmu in ("TwoLinkArm", "PaperTrajectory", "ANSFTSMC", "NSTSMC", "NSFTSMC", "CTC"):
        # the Real parameters that declare no valid range (no min, max nor Range annotation): any finite number
        root = ElementTree.fromstring(zipfile.ZipFile(fmu_dir / f"{fmu}.fmu").read("modelDescription.xml"))
        free = [v.get("name") for v in root.iter("ScalarVariable") if v.get("causality") == "parameter"
                and v.find("Real") is not None and v.find(".//Range[@valid]") is None]
        for k, name in enumerate(free):
            value = (math.nan, math.inf, -math.inf)[k % 3]
            instance = Instance(fmu_dir / f"{fmu}.fmu")
            assert instance.initialize({name: value}) == ERROR, name
            assert instance.errors() == [f"parameter {name} = {value!r} is not a finite number"]
            instance.free()
            checked.append(name)
    assert "q_start[1]" in checked and "dq_start[2]" in checked, checked


def test_all_bad_parameters_are_reported_at_once(fmu_dir):
    instance = Instance(fmu_dir / "ANSFTSMC.fmu")
    assert instance.initialize({"a": 0.9, "gamma": 2.0}) == ERROR
    assert [m.split(" = ")[0] for m in instance.errors()] == ["parameter a", "parameter gamma"]
    instance.free()


def test_bad_switching_enumeration(fmu_dir):
    instance = Instance(fmu_dir / "ANSFTSMC.fmu")
    assert instance.initialize(integers={"switching": 3}) == ERROR
    assert instance.errors() == ["parameter switching = 3 is invalid; allowed values: 1 (sign), 2 (tanh)"]
    instance.free()


@pytest.mark.parametrize("name, value, expected", [
    ("k1", 6.0, "parameter k1 = 6.0 is outside the recommended range [0.5, 5.0]; running anyway"),
    ("a", 2.5, "parameter a = 2.5 is outside the recommended range [1.1, 2.0]; running anyway"),
    ("m", 0.5, "parameter m = 0.5 is outside the recommended range [5e-05, 0.1]; running anyway"),
])
def test_outside_recommended_range_warns_and_runs(fmu_dir, name, value, expected):
    instance = Instance(fmu_dir / "ANSFTSMC.fmu")
    assert instance.initialize({name: value}) == WARNING
    assert [text for level, text in instance.messages if level == "Warning"] == [expected]
    assert instance.do_step(0.0, 1e-3) == OK
    instance.free()


WARNINGS_AS_OK = """
import sys
sys.path.insert(0, sys.argv[2])
from fmi_helpers import Instance
instance = Instance(sys.argv[1])
print("status", instance.initialize({"k1": 6.0}), instance.do_step(0.0, 1e-3))
print("warnings", [text for level, text in instance.messages if level == "Warning"])
"""


@pytest.mark.parametrize("setting, status", [("1", OK), ("0", WARNING), ("", WARNING)])
def test_warnings_as_ok_for_hosts_that_stop_on_a_warning(fmu_dir, tmp_path, setting, status):
    # ANSFTSMC_WARNINGS_AS_OK=1 (read by the shim when it loads): a parameter outside its recommended
    # range returns fmi2OK (OMSimulator stops on anything else), and the warning is still logged
    script = tmp_path / "warnings.py"
    script.write_text(WARNINGS_AS_OK)
    done = subprocess.run([sys.executable, str(script), str(fmu_dir / "ANSFTSMC.fmu"), str(Path(__file__).parent)],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "ANSFTSMC_WARNINGS_AS_OK": setting})
    assert f"status {status} {OK}" in done.stdout, done.stdout + done.stderr
    assert "parameter k1 = 6.0 is outside the recommended range [0.5, 5.0]; running anyway" in done.stdout


@pytest.mark.parametrize("fmu, name", [("ANSFTSMC", "q[1]"), ("ANSFTSMC", "ddq_ref[2]"),
                                       ("TwoLinkArm", "tau[2]"), ("TwoLinkArm", "tau_ext[1]")])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input_makes_do_step_fail(fmu_dir, fmu, name, value):
    instance = Instance(fmu_dir / f"{fmu}.fmu")
    assert instance.initialize() == OK
    assert instance.set_real({name: value}) == OK
    assert instance.do_step(0.0, 1e-3) == ERROR
    assert instance.errors() == [f"fmi2DoStep at t = 0.0: input {name} = {value!r} is not finite;"
                                 " inputs must be finite numbers"]
    instance.free()


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan])
def test_invalid_step_size(fmu_dir, h):
    instance = Instance(fmu_dir / "TwoLinkArm.fmu")
    assert instance.initialize() == OK
    assert instance.do_step(0.0, h) == ERROR
    assert instance.errors() == [f"fmi2DoStep: communicationStepSize = {h!r} is invalid; it must be a finite number > 0"]
    instance.free()


def test_wrong_state_and_unknown_value_reference(fmu_dir):
    instance = Instance(fmu_dir / "ANSFTSMC.fmu")
    assert instance.do_step(0.0, 1e-3) == ERROR
    assert instance.errors()[-1] == ("fmi2DoStep is not allowed in the instantiated state"
                                     " (allowed in: step mode)")
    instance.free()
    instance = Instance(fmu_dir / "ANSFTSMC.fmu")
    assert instance.initialize() == OK
    assert instance.set_real({"k1": 3.0}) == ERROR
    assert instance.errors()[-1] == ("fmi2SetReal: cannot set k1 in the step mode state:"
                                     " fixed parameters can only be set before fmi2ExitInitializationMode")
    instance.free()
    instance = Instance(fmu_dir / "ANSFTSMC.fmu")
    instance.vr["nonexistent"] = 999
    assert instance.get_real(["nonexistent"])[0] == ERROR
    assert instance.errors()[-1].startswith("fmi2GetReal: unknown value reference in [999];")
    instance.free()


def test_setting_an_output_is_refused(fmu_dir):
    instance = Instance(fmu_dir / "TwoLinkArm.fmu")
    assert instance.initialize() == OK
    assert instance.set_real({"q[1]": 0.0}) == ERROR
    assert instance.errors()[-1] == "fmi2SetReal: cannot set q[1] in the step mode state: outputs cannot be set"
    instance.free()


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_a_failing_step_names_the_component_the_time_and_the_message(fmu_dir, master):
    # the plant refuses a step that needs more than 100,000 RK4 sub-steps; the master must blame it
    # (not the component it stepped before or fetched from) at the step's time
    from ansftsmc.paper import paper_system
    from cosim import CosimError, simulate
    with pytest.raises(CosimError) as error:
        simulate(paper_system(fmu_dir, parameters={"plant": {"max_internal_step": 1e-9}}), stop_time=0.01,
                 master=master)
    message = str(error.value)
    assert message.startswith("component 'plant' at t = 0 s: fmi2DoStep failed with status 3 (error)"), message
    assert "needs 1000000 RK4 sub-steps of at most max_internal_step = 1e-09" in message


#: the recommended ranges of the paper's Remark 5 (docs/fmus.md, "Errors"), closed at both ends
REMARK_5 = {"k1": (0.5, 5.0), "k2": (0.5, 5.0), "lambda1": (0.5, 5.0), "lambda2": (0.5, 5.0), "a": (1.1, 2.0),
            "gamma": (0.1, 0.9), "eta": (0.02, 0.2), "m": (5e-05, 0.1)}


@pytest.mark.parametrize("name", sorted(REMARK_5))
def test_recommended_ranges_are_remark_5_closed(fmu_dir, name):
    low, high = REMARK_5[name]
    for value, warned in ((low, False), (high, False), (low * (1 - 1e-9), True), (high * (1 + 1e-9), True)):
        instance = Instance(fmu_dir / "ANSFTSMC.fmu")
        assert instance.initialize({name: value}) == (WARNING if warned else OK), (name, value)
        warnings = [text for level, text in instance.messages if level == "Warning"]
        assert warnings == ([f"parameter {name} = {value!r} is outside the recommended range [{low!r}, {high!r}];"
                             " running anyway"] if warned else []), (name, value)
        instance.free()


@pytest.mark.slow   # builds an FMU of its own (~2 s)
def test_a_bug_in_a_model_is_an_fmi_error_with_its_traceback_not_a_crash(tmp_path):
    # bug caught: an exception of a model hook swallowed (the step "succeeds") or let through to
    # pythonfmu (fmi2Fatal, then a double free at fmi2FreeInstance)
    from pathlib import Path
    from ansftsmc.build import ROOT, build_fmu
    path = build_fmu("BrokenStep", tmp_path, module="broken_model", class_name="BrokenStep",
                     roots=(Path(__file__).resolve().parent / "models", ROOT), log=lambda *_: None)
    fmu = Instance(path)
    assert fmu.initialize() == OK
    assert fmu.do_step(0.0, 1e-3) == ERROR
    assert fmu.errors()[0].startswith("fmi2DoStep failed: ZeroDivisionError('float division by zero')")
    assert "Traceback" in fmu.errors()[0]
    assert fmu.do_step(0.0, 1e-3) == ERROR                       # the instance stays in the error state
    fmu.free()


BAD_INIT = """
import sys, tempfile
sys.path.insert(0, sys.argv[2])
from cosim.fmi import Component
from cosim.system import ComponentDescription
component = Component(ComponentDescription("bad", sys.argv[1]), tempfile.mkdtemp())
try:
    component.instantiate()
except Exception:
    print("refused")
for level, text in component.messages:
    print(level, text)
"""


@pytest.mark.slow   # builds an FMU of its own (~2 s)
def test_a_percent_in_pythonfmus_own_report_is_text_not_a_format(tmp_path):
    # pythonfmu hands the logger each message as the printf format, with no arguments; its own
    # report of an exception (here the constructor's, with "%s" in its text) is not escaped, and the
    # shim formatted it: vsnprintf read arguments that were never passed (a segfault of the host)
    from ansftsmc.build import ROOT, build_fmu
    path = build_fmu("BadInit", tmp_path, module="bad_init_model", class_name="BadInit",
                     roots=(Path(__file__).resolve().parent / "models", ROOT), log=lambda *_: None)
    script = tmp_path / "bad_init.py"
    script.write_text(BAD_INIT)
    done = subprocess.run([sys.executable, str(script), str(path), str(ROOT)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and "refused" in done.stdout, (done.returncode, done.stdout + done.stderr)
    assert "RuntimeError('cannot open %s: 100%s done %s%s%s%s%s%s')" in done.stdout, done.stdout


def test_value_reference_one_past_the_end_is_unknown(fmu_dir):
    # bug caught: 0 <= vr <= len(values) (then an IndexError, reported as a bug, not as the host's error)
    fmu = Instance(fmu_dir / "TwoLinkArm.fmu")
    n_reals = sum(1 for v in read_model_description(str(fmu_dir / "TwoLinkArm.fmu")).modelVariables
                  if v.type == "Real")
    assert fmu.status("fmi2SetReal", (ctypes.c_uint32 * 1)(n_reals), 1, (ctypes.c_double * 1)(1.0)) == ERROR
    assert fmu.errors() == [f"fmi2SetReal: unknown value reference {n_reals}; the Real value references of"
                            f" TwoLinkArm are 0..{n_reals - 1}"]
    fmu.free()


def test_getters_work_in_the_error_state(fmu_dir):
    # FMI 2.0 (4.2.4): after fmi2Error only getters, fmi2Reset and fmi2FreeInstance; bug caught: the
    # Integer or Boolean getters refused there
    fmu = Instance(fmu_dir / "ANSFTSMC.fmu")
    assert fmu.initialize(reals={"a": 0.5}) == ERROR
    vr = fmu.vr
    out_i = (ctypes.c_int * 1)()
    assert fmu.status("fmi2GetInteger", (ctypes.c_uint32 * 1)(vr["switching"]), 1, out_i) == OK and out_i[0] == 1
    out_b = (ctypes.c_int * 1)()
    assert fmu.status("fmi2GetBoolean", (ctypes.c_uint32 * 1)(vr["limit_torque"]), 1, out_b) == OK and out_b[0] == 0
    fmu.free()
