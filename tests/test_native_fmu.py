"""Native C FMUs (fmu_build/native) against their Python twins, the independent reference: the same outputs
bit for bit (float.hex) step by step and in the closed paper loop, the same errors and messages."""
import random
import re
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

import fmu_build
from ansftsmc.build import build_fmu, model_class
from ansftsmc.paper import paper_system
from boundaries import ROOT
from cosim import simulate
from fmi_helpers import ERROR, OK, WARNING, Instance
from fmu_build import BuildError, ModelSource
from fmu_build.native.build import build_native_fmu, needed_libraries
from fmu_build.sources import model_class as model_class_of

MODELS = ("PaperTrajectory", "TwoLinkArm", "ANSFTSMC", "CTC", "NSTSMC", "NSFTSMC")

pytestmark = pytest.mark.slow   # native FMUs of four models built, and an ASan one (~25 s of CPU)


@pytest.fixture(scope="module")
def native_dir(tmp_path_factory):
    directory = tmp_path_factory.mktemp("native")
    for model in MODELS:
        build_fmu(model, directory, force=True, log=lambda *_: None, native=True)
    return directory


@pytest.fixture(scope="module")
def python_dir(lean_build):
    return lean_build(*MODELS)      # the session's lean FMUs: the shim's tests use three of them


def test_a_native_fmu_needs_only_libc_and_libm_and_carries_its_sources(native_dir, tmp_path):
    for model in MODELS:
        path = native_dir / f"{model}.fmu"
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
            archive.extract(f"binaries/linux64/{model}.so", tmp_path)
            xml = archive.read("modelDescription.xml").decode()
        assert {"sources/model.c", "sources/native_fmi2.c", "sources/native_rt.c"} <= set(names)
        assert '<File name="model.c"' in xml and "pythonfmu" not in xml
        assert sorted(needed_libraries(tmp_path / f"binaries/linux64/{model}.so")) == ["libc.so.6", "libm.so.6"]
        assert validate_fmu(str(path)) == [], model


def test_the_model_description_is_the_python_twins_but_for_the_implementation(native_dir, python_dir):
    from fmpy import read_model_description
    for model in MODELS:
        native, python = (read_model_description(str(d / f"{model}.fmu")) for d in (native_dir, python_dir))
        keys = ("name", "valueReference", "causality", "variability", "initial", "type", "start", "min", "max",
                "unit", "description", "declaredType")
        assert [[str(getattr(v, k, None)) for k in keys] for v in native.modelVariables] == \
            [[str(getattr(v, k, None)) for k in keys] for v in python.modelVariables]
        assert native.guid != python.guid


def hexes(values):
    return [float(x).hex() for x in values]


def drive(path, outputs, inputs, parameters, steps, seed, h=1e-3, integers=None, booleans=None, *, open_fmu=Instance,
          errors_of=lambda fmu: fmu.errors(), after_step=lambda fmu, t, h: None):
    """Every output after initialisation and after every step, with random inputs and step sizes; on a failing
    step its ``errors_of`` the FMU.  ``after_step(fmu, t, h)`` checks a step that succeeded."""
    rng = random.Random(seed)
    fmu = open_fmu(path)
    record = []
    try:
        assert fmu.initialize(parameters, integers, booleans) in (OK, WARNING)
        record.append(fmu.get_real(outputs))
        t = 0.0
        for _ in range(steps):
            if inputs:
                assert fmu.set_real({name: rng.uniform(-lo, lo) for name, lo in inputs.items()}) == OK
            step = h if rng.random() < 0.8 else h * rng.choice([0.5, 2.5, 0.1234])
            status = fmu.do_step(t, step)
            record.append((status, fmu.get_real(outputs)[1]))
            if status != OK:
                record.append(errors_of(fmu))
                break
            after_step(fmu, t, step)
            t += h
    finally:
        fmu.free()
    return [r if isinstance(r, list) and r and isinstance(r[0], str) else (r[0], hexes(r[1])) for r in record]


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
    ("NSTSMC", {"q[1]": 2.0, "q[2]": 2.0, "dq[1]": 3.0, "dq[2]": 3.0, "q_ref[1]": 2.0, "ddq_ref[2]": 1.0}, {}, {}, {}),
    ("NSTSMC", {"q[1]": 2.0, "dq[2]": 3.0}, {"mu1": 5.0, "mu2": 7.0, "tau_max": 30.0}, {"switching_term": 2},
     {"limit_torque": True}),
    ("NSFTSMC", {"q[1]": 2.0, "q[2]": 2.0, "dq[1]": 3.0, "dq[2]": 3.0, "q_ref[2]": 1.0, "ddq_ref[1]": 1.0}, {}, {}, {}),
    ("NSFTSMC", {"q[1]": 1.0, "dq[1]": 2.0}, {"delta": 0.0, "Gamma1[2]": 1.5, "tau_max": 15.0}, {},
     {"limit_torque": True}),
]


@pytest.mark.parametrize("model, inputs, parameters, integers, booleans", CASES)
def test_a_native_fmu_steps_as_its_python_twin_to_the_bit(native_dir, python_dir, model, inputs, parameters,
                                                          integers, booleans):
    from fmpy import read_model_description
    outputs = [v.name for v in read_model_description(str(python_dir / f"{model}.fmu")).modelVariables
               if v.causality == "output"]
    runs = [drive(d / f"{model}.fmu", outputs, inputs, parameters, 300, seed=11, integers=integers, booleans=booleans)
            for d in (python_dir, native_dir)]
    assert len(runs[0]) >= 301 and runs[0] == runs[1]


def test_an_unmeasured_arm_state_going_non_finite_fails_alike(native_dir, python_dir):
    # huge torques: the arm's state overflows; both FMUs fail at the same step with the same message
    runs = [drive(d / "TwoLinkArm.fmu", ["q[1]", "q[2]"], {"tau[1]": 1e300, "tau[2]": 1e300}, {"m2": 1e-6, "J2": 1e-9},
                  50, seed=3) for d in (python_dir, native_dir)]
    assert runs[0][-2][0] == ERROR and runs[0][:-1] == runs[1][:-1]
    assert [m.split("\n")[0] for m in runs[0][-1]] == runs[1][-1]


@pytest.mark.parametrize("controller, parameters", [("ANSFTSMC", {"switching": 1}), ("ANSFTSMC", {"switching": 2}),
                                                    ("NSTSMC", {}), ("NSTSMC", {"switching_term": 2}),
                                                    ("NSFTSMC", {}), ("NSFTSMC", {"delta": 0.0})])
def test_the_closed_paper_loop_of_native_fmus_is_the_python_loop_to_the_bit(native_dir, python_dir, controller,
                                                                            parameters):
    results = []
    for directory in (python_dir, native_dir):
        system = paper_system(directory, f"{controller}.fmu", parameters={"controller": parameters})
        results.append(simulate(system, stop_time=10.0, step_size=1e-3))
    python, native = results
    assert len(python) == 10001 and python.dtype == native.dtype
    for name in python.dtype.names:
        assert np.array_equal(python[name].view(np.uint64), native[name].view(np.uint64)), name


def test_fmpy_simulates_a_native_fmu(native_dir):
    result = simulate_fmu(str(native_dir / "TwoLinkArm.fmu"), stop_time=0.5, output_interval=1e-3)
    assert len(result) == 501 and np.all(np.isfinite(result["q[1]"]))


def messages_of(path, calls):
    """(statuses, error and warning messages) of a sequence of calls on a new instance."""
    instance = Instance(path)
    try:
        statuses = [call(instance) for call in calls]
        return statuses, [text.split("\n")[0] for level, text in instance.messages if level in ("Error", "Warning")]
    finally:
        instance.free()


ERROR_SEQUENCES = {
    "ANSFTSMC": [
        # a parameter out of range, one outside its recommended range, an enumeration out of range
        [lambda i: i.initialize({"gamma": 1.5, "k1": 7.0, "b_hat_start[2]": -1.0}, {"switching": 3}),
         lambda i: i.do_step(0.0, 1e-3), lambda i: i.get_real(["tau[1]"])[0]],
        # only a warning
        [lambda i: i.initialize({"k1": 7.0}), lambda i: i.do_step(0.0, 1e-3)],
        # out of order; then a bad step size, a non-finite input
        [lambda i: i.do_step(0.0, 1e-3), lambda i: i.status("fmi2Reset"), lambda i: i.initialize(),
         lambda i: i.set_real({"k1": 1.0}), lambda i: i.status("fmi2Reset"), lambda i: i.initialize(),
         lambda i: i.do_step(0.0, -1.0), lambda i: i.status("fmi2Reset"), lambda i: i.initialize(),
         lambda i: i.set_real({"q[1]": float("inf")}), lambda i: i.do_step(0.0, 1e-3)],
        # an output cannot be set; an unknown value reference
        [lambda i: i.set_real({"tau[1]": 1.0}), lambda i: i.status("fmi2Reset"),
         lambda i: i.status("fmi2GetReal", (__import__("ctypes").c_uint32 * 2)(0, 999), 2,
                            (__import__("ctypes").c_double * 2)()),
         lambda i: i.status("fmi2Terminate")],
    ],
    "NSTSMC": [
        [lambda i: i.initialize({"mu1": 5.0, "mu2": 2.0})],                   # extra_parameter_problems
        # M0 not finite: linalg's ValueError, on a forked path, in the initial outputs (the model's own raise)
        [lambda i: i.initialize({"m2": 1e308, "l2": 1e10}), lambda i: i.do_step(0.0, 1e-3)],
        # |e2| ** (r - 1) overflows (r = 1.75, a huge error): SampledController's except OverflowError, as in Python
        [lambda i: i.initialize({"mu1": 0.4, "mu2": 0.7}), lambda i: i.set_real({"q[1]": 1e5, "dq[1]": 1e200}),
         lambda i: i.do_step(0.0, 1e-3)],
        [lambda i: i.initialize({"mu1": 0.4, "mu2": 0.7}), lambda i: i.set_real({"dq[2]": 1e300}),
         lambda i: i.do_step(0.0, 1e-3)],
    ],
    "NSFTSMC": [
        [lambda i: i.initialize({"Gamma1[1]": 40.0}), lambda i: i.set_real({"q[1]": 1e300}), lambda i: i.do_step(0.0, 1e-3)],
        [lambda i: i.initialize({"Gamma1[2]": 3.0}), lambda i: i.set_real({"q[2]": 1e200}), lambda i: i.do_step(0.0, 1e-3)],
        [lambda i: i.initialize({"m2": 1e308, "l2": 1e10}), lambda i: i.do_step(0.0, 1e-3)],
        [lambda i: i.initialize(), lambda i: i.set_real({"q[1]": 1.0}), lambda i: i.do_step(0.0, 1e-3),
         lambda i: i.set_real({"J1": 1e308}), lambda i: i.do_step(1e-3, 1e-3)],
    ],
    "TwoLinkArm": [
        [lambda i: i.initialize({"max_internal_step": 1e-9}), lambda i: i.do_step(0.0, 1.0)],
        [lambda i: i.initialize({"max_internal_step": 0.0})],
        # a parameter without a declared range that is not a number
        [lambda i: i.initialize({"q_start[1]": float("inf"), "dq_start[2]": float("nan")})],
    ],
}


@pytest.mark.parametrize("model, k", [(m, k) for m, seqs in ERROR_SEQUENCES.items() for k in range(len(seqs))])
def test_errors_and_warnings_are_the_python_twins(native_dir, python_dir, model, k):
    calls = ERROR_SEQUENCES[model][k]
    python, native = (messages_of(d / f"{model}.fmu", calls) for d in (python_dir, native_dir))
    assert python == native
    assert python[1], "the sequence logs something"


def test_a_native_copy_with_start_values_runs_as_the_python_copy(native_dir, python_dir, tmp_path):
    from fmu_build.start_values import with_start_values

    values = {"ANSFTSMC": {"k1": 3.5, "epsilon": 0.25, "switching": 2, "limit_torque": True, "tau_max": 30.0,
                           "q[1]": 0.5},
              "TwoLinkArm": {"m2": 2.0, "q_start[1]": -0.3, "disturbance": False}}
    for model, starts in values.items():
        outputs = [v.name for v in model_class(model)(instance_name="x").variables if v.causality == "output"]
        runs = []
        for kind, directory in (("python", python_dir), ("native", native_dir)):
            copy = with_start_values(directory / f"{model}.fmu", starts, tmp_path / kind / f"{model}.fmu")
            runs.append(drive(copy, outputs, {}, {}, 200, seed=5))
        default = drive(native_dir / f"{model}.fmu", outputs, {}, {}, 200, seed=5)
        assert runs[0] == runs[1] and runs[1] != default, model


BAD_START_FILES = ['[1]', '{"nope": 1}', '{"k1": "a\'b"}', '{"k1": true}', '{"limit_torque": 1}', '{"k1": 1, }',
                   '{"k1" 1}', 'not json', '{"k1": 1} x', '{"k1": 1e400}', '{"switching": 2.0}', '',
                   ' \n {"k1": [1, 2.5, {"a": null}]}', '{"k1": 2, "k1": "x"}', '{"k1": "\\x"}', '{"k1": "a\nb"}',
                   '{"tau[1]": 1}', '{"k1": 1' + '0' * 400 + '}', '\ufeff{}', '{"k1": -Infinity}', '{"k1": 01}',
                   '{"switching": 99}', '{"caf\u00e9": 1,', '{"k1": "\\u00e9\\ud83d\\ude00"}', '{"a', '"x"', '3 4',
                   '{"q[1]": 0.1, "k1": NaN}', '{"k1": 3,\n  "epsilon": 0.2,\n  "limit_torque": fals}']


@pytest.mark.parametrize("text", BAD_START_FILES)
def test_a_start_values_file_that_cannot_be_used_fails_as_in_the_python_fmu(native_dir, python_dir, tmp_path, text):
    calls = [lambda i: i.status("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0), lambda i: i.initialize(),
             lambda i: [repr(x) for x in i.get_real(["tau[1]", "k1", "epsilon", "q[1]"])[1]],
             lambda i: i.status("fmi2Reset"), lambda i: i.status("fmi2EnterInitializationMode")]
    results = []
    for kind, directory in (("python", python_dir), ("native", native_dir)):
        copy = tmp_path / f"{kind}.fmu"
        with zipfile.ZipFile(directory / "ANSFTSMC.fmu") as source, zipfile.ZipFile(copy, "w") as target:
            for item in source.infolist():
                target.writestr(item, source.read(item))
            target.writestr("resources/start_values.json", text)
        instance = Instance(copy, setup=False)
        try:
            statuses = [call(instance) for call in calls[:1]]
            if statuses[0] == OK:
                statuses += [call(instance) for call in calls[1:]]
            else:
                statuses += [calls[2](instance), calls[3](instance), calls[4](instance)]
            results.append((statuses, [(level, text.split("\n")[0]) for level, text in instance.messages
                                       if level in ("Error", "Warning")]))
        finally:
            instance.free()
    assert results[0] == results[1]
    assert results[0][1], "the file is refused or a value is"


@pytest.fixture(scope="module")
def warner(tmp_path_factory):
    """tests/models/warning_model.py's Warner: (Python FMU, native FMU)."""
    from pathlib import Path
    from ansftsmc.build import ROOT

    roots, directory = (Path(__file__).resolve().parent / "models", ROOT), tmp_path_factory.mktemp("warner")
    return [build_fmu("Warner", directory / kind, module="warning_model", class_name="Warner", roots=roots, force=True,
                      log=lambda *_: None, **({"native": True} if kind == "native" else {"self_contained": False}))
            for kind in ("python", "native")]


def test_warnings_and_errors_logged_by_traced_code_are_the_python_twins(warner):
    """A warning after a fork, one in a choose() branch, an error without failing, then a failure: the same
    statuses and messages at the same steps."""
    runs = []
    for path in warner:
        instance = Instance(path)
        try:
            record = [instance.initialize({"limit": 2.5})]
            for k, u in enumerate([0.5, 3.0, -0.5, -3.0, 7.0, 4.0, 1e5, 1.0]):
                record.append((instance.set_real({"u": u}), instance.do_step(k * 0.1, 0.1),
                               hexes(instance.get_real(["y"])[1]), len(instance.messages)))
            record.append([(level, text.split("\n")[0]) for level, text in instance.messages])
        finally:
            instance.free()
        runs.append(record)
    assert runs[0] == runs[1]
    levels = [level for level, _ in runs[0][-1]]
    assert levels.count("Warning") == 7 and levels.count("Error") >= 2, runs[0][-1]


@pytest.mark.parametrize("calls", [
    [lambda i: i.initialize({"limit": 1e301})],                                  # its own ValueError
    [lambda i: i.initialize({"limit": 5.0})],                                    # a division by zero
    [lambda i: i.initialize({"limit": 5.0005}), lambda i: i.do_step(0.0, 0.1)],  # a warning
    [lambda i: i.status("fmi2EnterInitializationMode"), lambda i: i.set_real({"limit": 1e301}),
     lambda i: i.get_real(["y"])[0], lambda i: i.status("fmi2ExitInitializationMode")],   # from fmi2GetReal
])
def test_an_exception_of_extra_parameter_problems_is_reported_as_by_the_python_twin(warner, calls):
    python, native = (messages_of(path, calls) for path in warner)
    assert python == native and python[1]


def test_free_twice_and_a_foreign_handle_do_not_crash(native_dir):
    import ctypes

    instance = Instance(native_dir / "PaperTrajectory.fmu")
    library = instance.fmu.dll
    component = ctypes.c_void_p(instance.fmu.component)
    library.fmi2FreeInstance(component)
    library.fmi2FreeInstance(component)                           # freed already: nothing
    library.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert library.fmi2DoStep(component, 0.0, 1e-3, 1) == ERROR      # refused, not read
    assert library.fmi2Terminate(ctypes.c_void_p(12345)) == ERROR
    instance._workdir.cleanup()


def test_the_sequences_pass_under_address_and_undefined_sanitizers(tmp_path):
    """tests/c_host/native_fmu_host.c drives an ASan/UBSan build through init errors, out-of-order calls,
    steps, FMU state and serialisation, and frees twice."""
    from pathlib import Path
    from fmu_build.native.compiler import compiler
    import importlib.util

    sanitize = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-fno-sanitize-recover=all")
    path = build_fmu("ANSFTSMC", tmp_path, native=True, extra_cflags=sanitize, log=lambda *_: None)
    with zipfile.ZipFile(path) as archive:
        archive.extractall(tmp_path / "unzipped")
    guid = __import__("re").search(r'guid="([^"]+)"', (tmp_path / "unzipped/modelDescription.xml").read_text()).group(1)
    headers = Path(importlib.util.find_spec("fmpy").origin).parent / "c-code"
    host = tmp_path / "host"
    source = Path(__file__).parent / "c_host" / "native_fmu_host.c"
    subprocess.run([compiler(), "-std=c99", "-Wall", "-Werror", *sanitize, f"-I{headers}", "-o", str(host), str(source),
                    "-ldl"], check=True)
    result = subprocess.run([str(host), str(tmp_path / "unzipped/binaries/linux64/ANSFTSMC.so"), guid],
                            capture_output=True, text=True, timeout=120,
                            env={"ASAN_OPTIONS": "detect_leaks=1", "PATH": "/usr/bin:/bin"})
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "runtime error" not in result.stderr and "AddressSanitizer" not in result.stderr
    assert "gamma = 1.5 is out of range" in result.stdout and "steps: 2000" in result.stdout


def test_a_native_build_is_the_same_bytes_from_any_folder(tmp_path):
    # the generated C names the model's files (a raise's place): relative to the import path, not to
    # the folder the build runs in, or the guid would change with it and every command rebuild
    import sys
    code = ("import sys; from ansftsmc.build import build_fmu;"
            " build_fmu('NSTSMC', sys.argv[1], native=True, force=True, log=lambda *_: None)")
    built = []
    for folder in (tmp_path / "a", tmp_path / "a" / "b" / "c"):
        folder.mkdir(parents=True)
        done = subprocess.run([sys.executable, "-c", code, str(folder / "out")], cwd=folder, capture_output=True,
                              text=True)
        assert done.returncode == 0, done.stderr
        built.append((folder / "out" / "NSTSMC.fmu").read_bytes())
    with zipfile.ZipFile(tmp_path / "a" / "out" / "NSTSMC.fmu") as archive:
        assert "fmu_common/linalg.py:" in archive.read("sources/model.c").decode()
    assert built[0] == built[1]


def test_a_model_that_fails_on_every_traced_run_is_not_built(tmp_path):
    # tests/models/strict_model.py refuses a parameter that is not a Python float: traced, every run of its
    # initialisation raises, and an FMU that fails at every call would be built as if it were the model
    from pathlib import Path
    from ansftsmc.build import ROOT
    from fmu_build.errors import BuildError

    roots = (Path(__file__).resolve().parent / "models", ROOT)
    with pytest.raises(BuildError) as caught:
        build_fmu("Strict", tmp_path, module="strict_model", class_name="Strict", roots=roots, force=True,
                  log=lambda *_: None, native=True)
    assert str(caught.value).startswith("Strict: every run of its initialisation on traced values ends in an error")
    assert "k must be a float" in str(caught.value) and not (tmp_path / "Strict.fmu").exists()
    python = build_fmu("Strict", tmp_path / "python", module="strict_model", class_name="Strict", roots=roots,
                       force=True, log=lambda *_: None, self_contained=False)
    assert python.exists()     # the Python FMU of the same model is fine


#: the tests' own models (tests/models/toolchain_demo), built by the toolchain itself
DEMO = (Path(__file__).resolve().parent / "models", ROOT)


def demo_source(module, class_name):
    return ModelSource(class_name, f"toolchain_demo.{module}", class_name, DEMO, ("fmu_common", "toolchain_demo"))


def test_a_scalar_state_and_a_loop_in_read_parameters_step_and_replay_as_in_the_python_twin(tmp_path):
    # the paper's and the robots' states are lists, and none loops in read_parameters(): a float state is laid
    # out and restored on its own, and the values kept after a loop are found past it
    source = demo_source("accumulator", "Accumulator")
    paths = [fmu_build.build_fmu(source, tmp_path / backend, version="1", backend=backend, log=lambda *_: None,
                                 **({"self_contained": False} if backend == "python" else {}))
             for backend in ("python", "native")]
    runs = [drive(path, ["y"], {"u": 3.0}, {"gain": 2.5}, 200, seed=2) for path in paths]
    assert runs[0] == runs[1] and len({run[1][0] for run in runs[0][1:]}) > 150   # the integral moves
    replays = []
    for path in paths:
        fmu = Instance(path)
        assert fmu.initialize({"gain": 2.5}) == OK and fmu.set_real({"u": 1.5}) == OK
        for k in range(20):
            assert fmu.do_step(k * 1e-3, 1e-3) == OK
        state, values = fmu.get_state(), []
        for _ in range(2):   # the same ten steps from the state taken after twenty
            for k in range(20, 30):
                assert fmu.do_step(k * 1e-3, 1e-3) == OK
                values.append(hexes(fmu.get_real(["y"])[1]))
            assert fmu.status("fmi2SetFMUstate", state) == OK
        fmu.free()
        assert values[:10] == values[10:] and values[0] != values[9]
        replays.append(values)
    assert replays[0] == replays[1]


def test_subroutines_are_one_c_function_each_and_step_and_fail_as_in_the_python_twin(tmp_path):
    # the oscillator's acceleration, called at the four RK4 stages of a repeat() body and in the init, with a
    # check inside it (its caller forks on a value computed before it) and the spring (a subroutine inside it,
    # one of whose values nothing uses), and a limiter whose fork goes on both ways (written in place)
    source = demo_source("oscillator", "Oscillator")
    paths = [fmu_build.build_fmu(source, tmp_path / backend, version="1", backend=backend, log=lambda *_: None,
                                 **({"self_contained": False} if backend == "python" else {}))
             for backend in ("python", "native")]
    outputs = ["x", "v", "a"]
    steady = [drive(path, outputs, {"u": 2000.0}, {"k": 3.0, "limit": 0.2}, 300, seed=4) for path in paths]
    assert steady[0] == steady[1] and len(steady[0]) == 301
    assert len({run[1][0] for run in steady[0][1:]}) > 100 and {run[1][0] for run in steady[0][1:]} >= {
        (0.2).hex(), (-0.2).hex()}      # the limiter took both of its sides
    endings = set()
    for u, c in ((1e300, -50.0), (-1e300, -50.0)):
        diverging = [drive(path, outputs, {"u": u}, {"c": c, "max_step": 4e-4}, 300, seed=4) for path in paths]
        assert diverging[0] == diverging[1] and diverging[0][-2][0] == ERROR
        assert diverging[0][-1][0].startswith("at t = ") and "is not finite" in diverging[0][-1][0]
        endings.add(diverging[0][-1][0].rsplit("; ", 1)[1])
    assert endings == {"the spring pulls", "the spring pushes"}
    model_c = zipfile.ZipFile(paths[1]).read("sources/model.c").decode()
    functions = re.findall(r"/\* (\w+) \(toolchain_demo/oscillator\.py:\d+\) \*/\n#define (\w+)_OUTPUTS", model_c)
    names = dict(functions)
    assert sorted(name for name, _ in functions) == ["acceleration", "spring"]      # not the limiter
    calls = {name: len(re.findall(rf"= {function.lower()}\(c, &err", model_c)) for name, function in names.items()}
    assert calls == {"acceleration": 5, "spring": 1}, calls
    assert model_c.count((0.1).hex()) == 1     # the spring's operations written once, not at each call


def test_a_log_with_a_category_is_a_build_error_naming_the_model(tmp_path):
    class LogsWithCategory(model_class_of(demo_source("fmu", "Ramp"))):
        def step(self, t, h):
            self.log("stepped", category="logAll")
            super().step(t, h)

    with pytest.raises(BuildError, match=r"^LogsWithCategory: log\(\) with a category cannot be built natively yet$"):
        build_native_fmu(LogsWithCategory, tmp_path, version="1", log=lambda *_: None)
