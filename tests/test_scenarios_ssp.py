"""Scenario files (checked before anything is instantiated) and the SSP export."""
import shutil
import subprocess
import sys

import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

from cosim import simulate
from ansftsmc.paper import SCENARIO_DIR, load
from cosim.scenario import ScenarioError, load_scenario
from cosim.ssp import export_ssp

PAPER = (SCENARIO_DIR / "paper.toml").read_text()


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def line_of(text, needle):
    return next(i for i, line in enumerate(text.splitlines(), start=1) if needle in line)


def test_paper_scenario_is_the_paper_system(fmu_dir):
    scenario = load("paper", fmu_dir=fmu_dir)
    assert (scenario.stop_time, scenario.step_size, scenario.master) == (10.0, 0.001, "gauss-seidel")
    assert scenario.system.step_order() == ["controller", "plant", "reference"]
    assert len(scenario.system.connections) == 12
    assert scenario.system.components["plant"] == fmu_dir / "TwoLinkArm.fmu"


@pytest.mark.parametrize("change, key, message", [
    (('["plant.q[1]", "controller.q[1]"]', '["plnt.q[1]", "controller.q[1]"]'), '"plnt.q[1]"',
     "(connections[3]): connection plnt.q[1] -> controller.q[1]: unknown component 'plnt';"
     " components are controller, plant, reference"),
    (('["plant.q[1]", "controller.q[1]"]', '["plant.q[9]", "controller.q[1]"]'), '"plant.q[9]"',
     "(connections[3]): component 'plant' ("),
    (('["plant.q[1]", "controller.q[1]"]', '["controller.q_ref[1]", "controller.q[1]"]'), '"controller.q_ref[1]", "controller.q[1]"',
     "(connections[3]): connection controller.q_ref[1] -> controller.q[1]: controller.q_ref[1] is an input, not an output"),
    (('["plant.q[1]", "controller.q[1]"]', '["plant.dq[1]", "controller.q[1]"]'), '"plant.dq[1]", "controller.q[1]"',
     "(connections[3]): connection plant.dq[1] -> controller.q[1]: unit 'rad/s' of plant.dq[1] does not match"
     " unit 'rad' of controller.q[1]"),
    (('# switching = "tanh"', 'swiching = "tanh"'), 'swiching =',
     "(parameters.controller.swiching): component 'controller' ("),
    (('# switching = "tanh"', 'switching = "tan"'), 'switching = "tan"',
     "(parameters.controller.switching): controller.switching = 'tan' is not one of sign, tanh"),
    (('# m2 = 1.8', 'm2 = "heavy"'), 'm2 = "heavy"', "(parameters.plant.m2): plant.m2 = 'heavy': a number is needed"),
    (('# m2 = 1.8', '"q[1]" = 0.5'), '"q[1]" = 0.5', "(parameters.plant.q[1]): plant.q[1] is an output;"
                                                 " only parameters and inputs can be set"),
    (('plant = "TwoLinkArm.fmu"', 'plant = "Missing.fmu"'), 'plant = "Missing.fmu"',
     "(components.plant): FMU 'Missing.fmu' of component 'plant' not found"),
    (('master = "gauss-seidel"', 'master = "newton"'), 'master = "newton"',
     "(master): master = 'newton' must be one of gauss-seidel, jacobi"),
    (('step_size = 0.001', 'step_size = -0.001'), 'step_size = -0.001', "(step_size): step_size = -0.001 must be > 0"),
    (('stop_time = 10.0', 'stop_tme = 10.0'), 'stop_tme', "(stop_tme): unknown key 'stop_tme'; valid keys are name,"),
])
def test_scenario_errors_name_file_line_and_key(fmu_dir, tmp_path, change, key, message):
    text = PAPER.replace(*change)
    assert text != PAPER
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as error:
        load_scenario(path, fmu_dir=fmu_dir)
    assert str(error.value).startswith(f"{path}, line {line_of(text, key)} ")
    assert message in str(error.value)


def test_malformed_toml(tmp_path):
    path = write(tmp_path, "stop_time = = 3\n")
    with pytest.raises(ScenarioError, match=r"s.toml: not valid TOML: .*line 1"):
        load_scenario(path)


def test_bad_override_names_the_override(fmu_dir):
    with pytest.raises(ScenarioError, match=r"paper.toml: parameter override controller.k9: component 'controller'"
                                            r" .* has no variable 'k9'") as error:
        load("paper", fmu_dir=fmu_dir, overrides={"controller": {"k9": 1.0}})
    assert error.value.key == "overrides.controller.k9"


def test_a_users_scenario_with_own_fmu_paths_and_record(fmu_dir, tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    shutil.copy(fmu_dir / "TwoLinkArm.fmu", models / "MyArm.fmu")
    text = ('name = "open loop"\nstop_time = 0.5\nrecord = ["arm.q[1]"]\n'
            '[components]\narm = "models/MyArm.fmu"\n[parameters.arm]\ntau_ext = 0\ndisturbance = false\n')
    with pytest.raises(ScenarioError, match=r"line 7 \(parameters.arm.tau_ext\): component 'arm' .* no variable"
                                            r" 'tau_ext'; did you mean tau_ext\[1\], tau_ext\[2\]\?"):
        load_scenario(write(tmp_path, text))
    scenario = load_scenario(write(tmp_path, text.replace("tau_ext = 0", "\"tau_ext[1]\" = 30.0")))
    result = simulate(scenario.system, stop_time=scenario.stop_time, step_size=scenario.step_size)
    assert result.dtype.names == ("time", "arm.q[1]") and result["arm.q[1]"][-1] > 1.0


def test_cli_runs_the_paper_scenario_by_default_and_swaps_the_controller(fmu_dir, tmp_path):
    done = subprocess.run([sys.executable, "-m", "ansftsmc", "run", "--controller", "NSFTSMC", "--stop-time", "0.3",
                           "--no-plots", "--build-dir", str(fmu_dir), "-q"], cwd=tmp_path, capture_output=True,
                          text=True)
    assert done.returncode == 0, done.stderr
    header = (tmp_path / "out" / "paper" / "results.csv").read_text().splitlines()[0]
    assert "controller.tau[1]" in header and "b_hat" not in header   # NSFTSMC has no b_hat


def test_cli_scenario_error_is_one_line(fmu_dir, tmp_path):
    path = write(tmp_path, PAPER.replace('# m2 = 1.8', 'm9 = 1.8'))
    done = subprocess.run([sys.executable, "-m", "ansftsmc", "run", str(path), "--build-dir", str(fmu_dir)],
                          cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert f"line {line_of(PAPER, '# m2 = 1.8')} (parameters.plant.m9)" in done.stderr


def system_parameter_set(ssd):
    """The components' parameter bindings of ``ssd`` as one fmpy ParameterSet with names ``component.variable``
    (fmpy.ssp.simulate_ssp applies only the set it is given)."""
    parameters = []
    for component in ssd.system.elements:
        for binding in component.parameterBindings:
            for parameter_set in binding.parameterValues:
                for p in parameter_set.parameters:
                    parameters.append(Parameter(name=f"{component.name}.{p.name}", type=p.type, value=p.value))
    return ParameterSet(name="bindings", parameters=parameters)


def test_exported_ssp_validates_and_matches_the_jacobi_master(fmu_dir, tmp_path):
    overrides = {"plant": {"m2": 1.8}, "controller": {"k1": 3.0, "switching": "tanh"}}
    scenario = load("paper", fmu_dir=fmu_dir, overrides=overrides)
    archive = export_ssp(scenario, tmp_path / "loop.ssp")
    ssd = read_ssd(str(archive), validate=True)   # against the SSP 1.0 schema fmpy ships (and each .ssv)
    # in initialisation order: the arm's initial angles need no torque, the controller's torque needs them
    assert [c.name for c in ssd.system.elements] == ["plant", "reference", "controller"]
    parameters = system_parameter_set(ssd)
    # the enumeration is written as its Integer twin, which every importer can set
    assert sorted((p.name, p.type, p.value) for p in parameters.parameters) == [
        ("controller.k1", "Real", "3.0"), ("controller.switching_code", "Integer", "2"), ("plant.m2", "Real", "1.8")]
    from_ssp = simulate_ssp(str(archive), stop_time=3.0, step_size=1e-3, parameter_set=parameters)
    # fmpy.ssp is a Jacobi master that starts from the inputs' start values and labels the
    # outputs after the step from t to t + h with t
    ours = simulate(scenario.system, stop_time=3.0, step_size=1e-3, master="jacobi", initial_exchange=False)
    n = min(len(from_ssp), len(ours) - 1)
    assert n >= 2999
    for name in ("plant.q[1]", "plant.q[2]", "controller.b_hat[3]"):
        np.testing.assert_allclose(from_ssp[name][:n], ours[name][1:n + 1], rtol=0, atol=1e-9)
    default = simulate(load("paper", fmu_dir=fmu_dir).system, stop_time=3.0, step_size=1e-3, master="jacobi",
                       initial_exchange=False)
    assert np.abs(default["plant.q[2]"][1:n + 1] - from_ssp["plant.q[2]"][:n]).max() > 1e-3   # the set arrived


def test_conflicting_enumeration_and_twin_are_refused(fmu_dir):
    with pytest.raises(ScenarioError, match=r"controller.switching = 'tanh' and controller.switching_code = 1"
                                            r" \(sign\) choose different items"):
        load("paper", fmu_dir=fmu_dir, overrides={"controller": {"switching": "tanh", "switching_code": 1}})
    agreeing = load("paper", fmu_dir=fmu_dir, overrides={"controller": {"switching": "tanh", "switching_code": 2}})
    assert agreeing.system.parameters["controller"] == {"switching": "tanh", "switching_code": 2}


def test_a_folder_named_like_a_scenario_does_not_hide_it(fmu_dir, tmp_path, monkeypatch):
    (tmp_path / "paper").mkdir()          # e.g. the output folder of an earlier run
    monkeypatch.chdir(tmp_path)
    assert load("paper", fmu_dir=fmu_dir).name == "paper"
