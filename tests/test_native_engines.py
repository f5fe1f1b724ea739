"""The native C FMUs of the paper loop (fmu_build/native) where the Python FMUs are proven: libcosim and
Ecos running the exported SSP and the API-built system, fmucontainer's FMI 2.0 and 3.0 containers in C
hosts with every Python hidden, one native FMU in fmuCheck's calling sequence with every Python hidden,
and FMU state got, serialised and set in the middle of a run. Each native result is compared with its
Python twin's (the lean FMUs: the independent reference) in the same engine or host, bit for bit.

The cross-check tree of the native FMUs against the committed references is test_native_cli's
(``cross-check --native`` then ``validate --cross-check --tolerance 0``)."""
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from ansftsmc.build import MODELS, build_all
from ansftsmc.paper import load
from cosim.ssp import export_ssp
from fmi_helpers import OK, Instance
from test_containers import container, record, run_in_c_host_without_python
from test_engines import ECOS, RECORD, run_engine

pytestmark = pytest.mark.slow   # native FMUs built, engines, containers and C hosts run

NATIVE_TOOL = "(fmu_build.native)"
# each case: the native run's settings and the Python run it must equal; the Integer twin of the
# enumeration (switching_code = 2) must give what switching = "tanh" gives
CASES = {
    "paper": ({"stop_time": 10.0}, {}),
    "NSFTSMC": ({"stop_time": 3.0, "components": {"controller": "NSFTSMC.fmu"}}, {}),
    "switching_code=2, m2=1.8": ({"stop_time": 3.0, "overrides": {"controller": {"switching_code": 2},
                                                                  "plant": {"m2": 1.8}}},
                                 {"overrides": {"controller": {"switching": "tanh"}, "plant": {"m2": 1.8}}}),
}


@pytest.fixture(scope="module")
def native_dir(tmp_path_factory):
    directory = tmp_path_factory.mktemp("native_loop")
    build_all(directory, native=True, log=lambda *_: None)
    return directory


@pytest.fixture(scope="module")
def python_dir(lean_build):
    return lean_build()


def assert_bit_identical(got, expected, names):
    assert len(got["time"]) == len(expected["time"]) > 1
    for name in names:
        a, b = (np.ascontiguousarray(x[name], dtype=np.float64) for x in (got, expected))
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), \
            f"{name}: max |diff| {np.max(np.abs(a - b))} at {np.argmax(np.abs(a - b) > 0)}"


def is_native(path):
    return NATIVE_TOOL in read_model_description(str(path)).generationTool


# ---- 1 and 4: libcosim and Ecos, the SSP archive and the API ------------------------------------------

@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("form", ["api", "ssp"])
@pytest.mark.parametrize("engine", ["libcosim", pytest.param("ecos", marks=ECOS)])
def test_an_engine_runs_the_native_loop_as_the_python_loop_to_the_bit(native_dir, python_dir, tmp_path, engine,
                                                                       form, case):
    native_settings, python_changes = CASES[case]
    stop_time = native_settings["stop_time"]
    results = []
    for label, directory, settings in (("native", native_dir, native_settings),
                                       ("python", python_dir, {**native_settings, **python_changes})):
        folder = tmp_path / label
        folder.mkdir()
        if form == "api":
            code, result, output = run_engine(folder, f"{engine}_system",
                                              {"stop_time": stop_time, "step_size": 1e-3, "record": RECORD},
                                              fmu_dir=directory, overrides=settings.get("overrides"),
                                              components=settings.get("components"))
        else:
            scenario = load("paper", fmu_dir=directory, overrides=settings.get("overrides"),
                            components=settings.get("components"))
            archive = export_ssp(scenario, folder / "loop.ssp")
            arguments = {"ssp": str(archive), "stop_time": stop_time, "step_size": 1e-3, "record": RECORD}
            if engine == "ecos":
                arguments["parameter_set"] = "paper"
            code, result, output = run_engine(folder, f"{engine}_ssp", arguments)
        assert code == 0, f"{label}: {output}"
        results.append(result)
    native, python = results
    assert len(native) == round(stop_time / 1e-3) + 1
    assert_bit_identical(native, python, ["time", *RECORD])


def test_the_exported_archive_carries_the_native_fmus(native_dir, tmp_path):
    # (so that the engine runs above are the native FMUs', not a Python FMU found on the way)
    archive = export_ssp(load("paper", fmu_dir=native_dir), tmp_path / "loop.ssp")
    with zipfile.ZipFile(archive) as files:
        for component in ("plant", "controller", "reference"):
            (tmp_path / f"{component}.fmu").write_bytes(files.read(f"resources/{component}.fmu"))
            assert is_native(tmp_path / f"{component}.fmu"), component


# ---- 2: fmucontainer's containers and a single FMU in C hosts, every Python hidden ----------------------

@pytest.mark.parametrize("fmi_version", [2, 3])
def test_the_native_container_in_a_c_host_without_python_is_the_python_container(native_dir, python_dir, tmp_path,
                                                                                  fmi_version):
    native, _ = container(native_dir, tmp_path / "native", None, fmi_version, cli=["--native"])
    python, _ = container(python_dir, tmp_path / "python", None, fmi_version, cli=["--lean"])
    names = record("paper")
    got = run_in_c_host_without_python(native, fmi_version, names, tmp_path / "native", 10.0)
    expected = simulate_fmu(str(python), stop_time=10.0, step_size=1e-3, output_interval=1e-3, output=names)
    # the host adds the step to its time, fmpy multiplies: the time column differs in its last bits
    np.testing.assert_allclose(got["time"], expected["time"], rtol=0, atol=1e-9)
    assert_bit_identical(got, expected, names)


def outputs_of(path):
    return [v.name for v in read_model_description(str(path)).modelVariables if v.causality == "output"]


def in_fmucheck_sequence(path, names, stop_time, h=1e-3):
    """``path`` run as fmi2_csv_host.c runs an FMU with no inputs (t added step by step, the last step
    ending on the stop time), in this process: {"time" and each of ``names``: array}."""
    instance = Instance(path)
    assert instance.initialize() == OK
    t, rows = 0.0, [[0.0, *instance.get_real(names)[1]]]
    while t < stop_time:
        last = t + h > stop_time - 1e-3 * h
        assert instance.do_step(t, stop_time - t if last else h) == OK
        t = stop_time if last else t + h
        rows.append([t, *instance.get_real(names)[1]])
    instance.free()
    return {name: np.array(column) for name, column in zip(["time", *names], zip(*rows))}


@pytest.mark.parametrize("model", ["TwoLinkArm", "PaperTrajectory"])
def test_a_native_fmu_in_fmuchecks_calling_sequence_without_python_is_its_python_twin(native_dir, python_dir,
                                                                                       tmp_path, model):
    names = outputs_of(native_dir / f"{model}.fmu")
    got = run_in_c_host_without_python(native_dir / f"{model}.fmu", 2, names, tmp_path, 2.0)
    expected = in_fmucheck_sequence(python_dir / f"{model}.fmu", names, 2.0)
    assert_bit_identical(got, expected, ["time", *names])
    assert np.ptp(got[names[0]]) > 0.1          # the arm falls, the reference moves


# ---- 3: FMU state in the middle of a run ---------------------------------------------------------------

@pytest.mark.parametrize("model", [model.name for model in MODELS])
def test_a_native_fmus_state_got_serialised_and_set_mid_run_replays_its_python_twins_run_to_the_bit(
        native_dir, python_dir, model):
    description = read_model_description(str(native_dir / f"{model}.fmu"))
    inputs = [v.name for v in description.modelVariables if v.causality == "input" and v.type == "Real"]
    outputs = outputs_of(native_dir / f"{model}.fmu")

    def run(instance, t0, seed, steps=500, h=1e-3):
        """The outputs (float.hex) after each step from ``t0``, with the random inputs of ``seed``."""
        rng = np.random.default_rng(seed)
        rows = []
        for k in range(steps):
            if inputs:
                assert instance.set_real(dict(zip(inputs, map(float, rng.uniform(-1, 1, len(inputs)))))) == OK
            assert instance.do_step(t0 + k * h, h) == OK
            rows.append([x.hex() for x in instance.get_real(outputs)[1]])
        return rows

    def started(directory):
        instance = Instance(directory / f"{model}.fmu")
        assert instance.initialize() == OK
        run(instance, 0.0, seed=1)
        return instance

    native = started(native_dir)
    state = native.get_state()
    blob = native.serialize(state)
    continued = run(native, 0.5, seed=2)
    assert native.status("fmi2SetFMUstate", state) == OK        # back to t = 0.5 in the same instance
    again = run(native, 0.5, seed=2)
    fresh = Instance(native_dir / f"{model}.fmu")               # a new instance, at t = 0, given the bytes
    assert fresh.initialize() == OK
    assert fresh.status("fmi2SetFMUstate", fresh.deserialize(blob)) == OK
    replayed = run(fresh, 0.5, seed=2)
    python = started(python_dir)
    twin = run(python, 0.5, seed=2)
    for instance in (native, fresh, python):
        instance.free()
    assert continued == twin, "the native run is not its Python twin's"
    assert again == continued, "fmi2SetFMUstate in the same instance does not replay"
    assert replayed == continued, "the deserialised state does not replay in a fresh instance"
