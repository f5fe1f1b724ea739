"""Model descriptions that validate, reproducible builds, FMU state, several instances."""
import shutil
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from ansftsmc.build import RUNTIME_PACKAGES, build_fmu
from ansftsmc.models import BY_NAME
from fmi_helpers import OK, Instance

MODEL_NAMES = sorted(BY_NAME)
MODULES = {name: model.module for name, model in BY_NAME.items()}


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_model_description_validates_clean(fmu_dir, model):
    assert validate_fmu(str(fmu_dir / f"{model}.fmu")) == []


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_fmpy_simulate_fmu_with_validation(fmu_dir, model):
    result = simulate_fmu(str(fmu_dir / f"{model}.fmu"), stop_time=0.05, output_interval=1e-3)
    assert len(result) == 51 and np.isfinite(result.view((float, len(result.dtype.names)))).all()


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_units_descriptions_and_default_experiment(fmu_dir, model):
    md = read_model_description(str(fmu_dir / f"{model}.fmu"))
    units = {u.name: u for u in md.unitDefinitions}
    experiment = md.defaultExperiment
    assert (float(experiment.startTime), float(experiment.stopTime), float(experiment.stepSize)) == (0, 10, 0.001)
    for v in md.modelVariables:
        assert v.description and len(v.description) > 10, v.name
        if v.type == "Real":
            assert v.unit in units and v.declaredType is not None, v.name
            if v.unit.startswith("rad"):
                assert v.displayUnit == v.unit.replace("rad", "deg"), v.name
    for u in units.values():
        assert u.baseUnit is not None
    rad = units.get("rad")
    if rad is not None:
        assert rad.baseUnit.rad == 1 and rad.displayUnits[0].factor == pytest.approx(57.29577951308232)
    assert all(u.dependencies == [] for u in md.outputs)  # outputs change only in doStep


def test_builds_are_reproducible(fmu_dir, tmp_path):
    first = fmu_dir / "ANSFTSMC.fmu"    # the session's build, in another folder at another time
    second = build_fmu("ANSFTSMC", tmp_path / "b", force=True, log=lambda *_: None)
    assert first.read_bytes() == second.read_bytes()
    with zipfile.ZipFile(first) as archive:
        text = archive.read("modelDescription.xml").decode()
    assert "generationDateAndTime" not in text and 'generationTool="ansftsmc-fmu' in text


def test_up_to_date_fmus_are_not_rebuilt(fmu_dir):
    before = (fmu_dir / "TwoLinkArm.fmu").stat().st_mtime_ns
    build_fmu("TwoLinkArm", fmu_dir, log=lambda *_: None)
    assert (fmu_dir / "TwoLinkArm.fmu").stat().st_mtime_ns == before


def _closed_loop_instances(fmu_dir):
    controller = Instance(fmu_dir / "ANSFTSMC.fmu", "controller")
    arm = Instance(fmu_dir / "TwoLinkArm.fmu", "arm")
    assert controller.initialize() == OK and arm.initialize() == OK
    return controller, arm


def _step_loop(controller, arm, t0, n, h=1e-3):
    """A tiny hand-written loop: constant reference, controller then arm."""
    outputs = []
    for k in range(n):
        t = t0 + k * h
        _, state = arm.get_real(["q[1]", "q[2]", "dq[1]", "dq[2]"])
        assert controller.set_real({"q[1]": state[0], "q[2]": state[1], "dq[1]": state[2], "dq[2]": state[3],
                                    "q_ref[1]": 1.2, "q_ref[2]": 1.3}) == OK
        assert controller.do_step(t, h) == OK
        _, tau = controller.get_real(["tau[1]", "tau[2]", "b_hat[1]", "b_hat[2]", "b_hat[3]"])
        assert arm.set_real({"tau[1]": tau[0], "tau[2]": tau[1]}) == OK
        assert arm.do_step(t, h) == OK
        outputs.append(arm.get_real(["q[1]", "q[2]", "dq[1]", "ddq[2]"])[1] + tau)
    return np.array(outputs)


def test_get_and_set_fmu_state_gives_bit_identical_reruns(fmu_dir):
    controller, arm = _closed_loop_instances(fmu_dir)
    _step_loop(controller, arm, 0.0, 3000)
    states = [instance.get_state() for instance in (controller, arm)]
    first = _step_loop(controller, arm, 3.0, 2000)
    for instance, state in zip((controller, arm), states):
        assert instance.status("fmi2SetFMUstate", state) == OK
    second = _step_loop(controller, arm, 3.0, 2000)
    np.testing.assert_array_equal(first, second)
    assert np.ptp(first[:, 5]) > 0  # b_hat really evolves over the re-run
    controller.free()
    arm.free()


def test_serialized_state_continues_identically_in_a_fresh_instance(fmu_dir):
    controller, arm = _closed_loop_instances(fmu_dir)
    _step_loop(controller, arm, 0.0, 1500)
    blobs = []
    for instance in (controller, arm):
        blobs.append(instance.serialize(instance.get_state()))
    expected = _step_loop(controller, arm, 1.5, 1000)
    controller.free()
    arm.free()
    controller, arm = _closed_loop_instances(fmu_dir)
    for instance, blob in zip((controller, arm), blobs):
        assert instance.status("fmi2SetFMUstate", instance.deserialize(blob)) == OK
    np.testing.assert_array_equal(_step_loop(controller, arm, 1.5, 1000), expected)
    controller.free()
    arm.free()


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_fmu_state_before_initialisation(fmu_dir, model):
    # FMI 2.0 allows fmi2GetFMUstate/fmi2SetFMUstate in the instantiated state: the internal state a
    # model lists must exist from instantiation on, and restoring it leaves a normal run
    instance = Instance(fmu_dir / f"{model}.fmu")
    state = instance.get_state()
    assert instance.status("fmi2SetFMUstate", state) == OK
    assert instance.initialize() == OK
    assert instance.do_step(0.0, 1e-3) == OK
    names = [v for v in instance.vr if v.startswith(("q[", "tau[", "q_ref["))]
    status, values = instance.get_real(names)
    instance.free()
    fresh = Instance(fmu_dir / f"{model}.fmu")
    assert fresh.initialize() == OK and fresh.do_step(0.0, 1e-3) == OK
    assert fresh.get_real(names) == (status, values) and status == OK
    fresh.free()


def test_two_instances_with_different_parameters_stepped_alternately(fmu_dir):
    def run(instance, n):
        out = []
        for k in range(n):
            assert instance.set_real({"tau[1]": 30.0, "tau[2]": 10.0}) == OK
            assert instance.do_step(k * 1e-3, 1e-3) == OK
            out.append(instance.get_real(["q[1]", "q[2]"])[1])
        return np.array(out)

    alone = []
    for m2 in (1.5, 2.5):
        instance = Instance(fmu_dir / "TwoLinkArm.fmu", f"alone{m2}")
        assert instance.initialize({"m2": m2}) == OK
        alone.append(run(instance, 500))
        instance.free()
    a, b = Instance(fmu_dir / "TwoLinkArm.fmu", "a"), Instance(fmu_dir / "TwoLinkArm.fmu", "b")
    assert a.initialize({"m2": 1.5}) == OK and b.initialize({"m2": 2.5}) == OK
    together_a, together_b = [], []
    for k in range(500):
        for instance, out in ((a, together_a), (b, together_b)):
            assert instance.set_real({"tau[1]": 30.0, "tau[2]": 10.0}) == OK
            assert instance.do_step(k * 1e-3, 1e-3) == OK
            out.append(instance.get_real(["q[1]", "q[2]"])[1])
    np.testing.assert_array_equal(np.array(together_a), alone[0])
    np.testing.assert_array_equal(np.array(together_b), alone[1])
    assert np.max(np.abs(alone[0] - alone[1])) > 1e-3
    a.free()
    b.free()


def test_each_fmu_carries_only_what_its_model_imports_and_its_guid_follows_only_that(tmp_path):
    # bug caught: every FMU shipping every model (a change of one law then changes all guids)
    from ansftsmc.build import ROOT, module_closure, source_digest
    files = {model: {str(p.relative_to(root)) for root, p in module_closure(module)}
             for model, module in MODULES.items()}
    assert "fmu_controller/ansftsmc/law.py" in files["ANSFTSMC"]
    assert not any(f.startswith(("fmu_controller/", "fmu_trajectory/")) for f in files["TwoLinkArm"])
    assert not any(f.startswith(("fmu_controller/", "fmu_plant/")) for f in files["PaperTrajectory"])
    assert "fmu_controller/ansftsmc/law.py" not in files["NSTSMC"] | files["NSFTSMC"]
    assert not any("robot_arm" in f for m in BY_NAME for f in files[m])      # the two-link FMUs
    # edit ANSFTSMC's law in a copy of the run-time sources: only ANSFTSMC's digest changes
    for package in RUNTIME_PACKAGES:
        shutil.copytree(ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__", "*.csv"))
    before = {model: source_digest(module, (tmp_path,)) for model, module in MODULES.items()}
    law = tmp_path / "fmu_controller" / "ansftsmc" / "law.py"
    edited = law.read_text().replace("lambda2 * sig(s, gamma)", "lambda2 * sig(s, gamma) * 1.0")
    assert edited != law.read_text()
    law.write_text(edited)
    after = {model: source_digest(module, (tmp_path,)) for model, module in MODULES.items()}
    assert {model for model in BY_NAME if before[model] != after[model]} == {"ANSFTSMC"}


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_model_description_carries_initial_ranges_and_display_units(fmu_dir, model):
    # bugs caught: initial="calculated"/"exact" dropped or swapped, a valid range's min not written,
    # the display unit of a type dropped (FMI 2.0 2.2.7, 2.2.2)
    md = read_model_description(str(fmu_dir / f"{model}.fmu"))
    for v in md.modelVariables:
        if v.causality in ("output", "parameter"):
            assert v.initial == {"output": "calculated", "parameter": "exact"}[v.causality], (v.name, v.initial)
    types = {t.name: t for t in md.typeDefinitions}
    if "Angle" in types:
        assert types["Angle"].displayUnit == "deg"
    positive = {"ANSFTSMC": "k1", "NSTSMC": "mu1", "NSFTSMC": "b0", "TwoLinkArm": "m1"}.get(model)
    if positive:
        v = next(v for v in md.modelVariables if v.name == positive)
        assert v.min is not None and float(v.min) == 0.0, (positive, v.min)


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_inputs_carry_no_initial_attribute(fmu_dir, model):
    # FMI 2.0 table of 2.2.7: causality "input" allows no "initial" (fmpy's reader fills defaults, so the
    # raw XML is read); bug caught: initial="exact" written for every variable that is not a parameter
    from xml.etree import ElementTree
    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    for v in root.iter("ScalarVariable"):
        if v.get("causality") == "input":
            assert v.get("initial") is None, v.get("name")
        if v.get("causality") == "parameter":
            assert v.get("initial") == "exact", v.get("name")


def test_enumerations_are_declared_by_their_type_names(fmu_dir):
    # bug caught: the enumeration's type name and description swapped in the declaration
    md = read_model_description(str(fmu_dir / "ANSFTSMC.fmu"))
    switching = next(v for v in md.modelVariables if v.name == "switching")
    assert switching.declaredType.name == "SwitchingFunction"
    assert [item.name for item in switching.declaredType.items] == ["sign", "tanh"]
    assert switching.description.startswith("Switching function: sign = law (22), tanh = law (39)")


@pytest.mark.slow   # ~9 s: every model's closure digested again after each model's edit
def test_an_edit_of_a_models_own_module_changes_that_models_guid_only(tmp_path):
    """Each two-link model's own module (its FMU class) and each robot model's, edited in a copy of
    the run-time sources: only the FMUs of that model get another digest (a shared helper living in
    one model's module would make the others change too: the robot's joint helpers lived in the arm's
    adapter, the two-link integrator in the dynamics every controller imports)."""
    from ansftsmc.build import ROOT, module_closure, source_digest
    from ansftsmc.robots import ROBOT_MODELS
    for package in RUNTIME_PACKAGES:
        shutil.copytree(ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__", "*.csv"))
    modules = {**MODULES,
               **{f"robot {suffix}": module for suffix, (module, _, _) in ROBOT_MODELS.items()}}
    robot_front = "fmu_controller.robot"      # a robot controller is its controller class behind this
    roots = (tmp_path,)

    def digests():
        return {name: source_digest(module, roots) + (source_digest(robot_front, roots)
                                                      if name.startswith("robot ") and "fmu_controller" in module
                                                      else "")
                for name, module in modules.items()}

    before = digests()
    for name, module in modules.items():
        if name.startswith("robot ") and module == MODULES.get(name[6:]):
            continue                           # a robot controller's own module is the two-link FMU's: below
        path = tmp_path.joinpath(*module.split(".")).with_suffix(".py")
        original = path.read_text()
        path.write_text(original + "\n# edited\n")
        after = digests()
        path.write_text(original)
        changed = {other for other in modules if before[other] != after[other]}
        sharing = {other for other, m in modules.items() if m == module}   # (robot controllers share it)
        assert changed == sharing, (name, changed)
    for name, module in modules.items():
        files = {str(p.relative_to(r)) for r, p in module_closure(module, roots)}
        if "controller" in module or "trajectory" in module:
            assert "fmu_plant/substeps.py" not in files, name
            assert "fmu_plant/robot_arm/fmu.py" not in files and "fmu_plant/two_link_arm/fmu.py" not in files, name
        if "joint_trajectory" in module:
            assert not files & {f"fmu_plant/robot_arm/{part}.py" for part in (
                "model", "frames", "kinematics", "crba", "rnea", "aba", "ltdl", "friction")}, name
