"""Copies of the project's FMUs with other start values (ansftsmc/start_values.py): the FMU takes
them from resources/start_values.json when it is instantiated, and its model description says the same."""
import json
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from ansftsmc.paper import load
from ansftsmc.start_values import StartValueError, with_start_values
from cosim import simulate
from cosim.fmi import Component
from cosim.system import ComponentDescription

VALUES = {"k1": 3.0, "switching": 2, "a": 1.5, "q[1]": 0.25}


def instance(fmu, workdir):
    """The FMU instantiated through cosim (which keeps its log messages), and its variables by name."""
    component = Component(ComponentDescription("copy", str(fmu)), str(workdir))
    component.instantiate()
    return component, {v.name: v for v in read_model_description(str(fmu)).modelVariables}


@pytest.fixture(scope="module")
def copy(fmu_dir, tmp_path_factory):
    return with_start_values(fmu_dir / "ANSFTSMC.fmu", VALUES, tmp_path_factory.mktemp("copy") / "ANSFTSMC.fmu")


def test_the_copy_says_and_has_the_new_start_values_also_after_reset(copy, fmu_dir, tmp_path):
    assert validate_fmu(str(copy)) == []
    variables = {v.name: v for v in read_model_description(str(copy)).modelVariables}
    original = {v.name: v for v in read_model_description(str(fmu_dir / "ANSFTSMC.fmu")).modelVariables}
    assert [float(variables[n].start) for n in ("k1", "a", "q[1]")] == [3.0, 1.5, 0.25]
    assert int(variables["switching"].start) == 2
    # every other variable as before
    assert all(variables[n].start == original[n].start for n in original if n not in VALUES)
    component, _ = instance(copy, tmp_path)
    slave = component.fmu
    try:
        for _ in range(2):
            assert slave.getReal([variables[n].valueReference for n in ("k1", "a", "q[1]")]) == [3.0, 1.5, 0.25]
            assert slave.getInteger([variables["switching"].valueReference]) == [2]
            slave.reset()
    finally:
        component.free()


def test_the_copy_runs_as_the_original_with_those_parameters_set(copy, fmu_dir):
    parameters = {k: v for k, v in VALUES.items() if "[" not in k}
    with_set = load("paper", fmu_dir=fmu_dir, overrides={"controller": dict(parameters, switching="tanh")}).system
    baked = load("paper", fmu_dir=fmu_dir).system
    baked.components["controller"] = str(copy)
    a = simulate(with_set, stop_time=1.0, step_size=1e-3)
    b = simulate(baked, stop_time=1.0, step_size=1e-3)
    default = simulate(load("paper", fmu_dir=fmu_dir).system, stop_time=1.0, step_size=1e-3)
    for name in ("plant.q[1]", "plant.q[2]", "controller.tau[1]", "controller.b_hat[1]"):
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert np.abs(a["controller.tau[1]"] - default["controller.tau[1]"]).max() > 1.0     # they did change it


@pytest.mark.parametrize("values, message", [
    ({"k9": 1.0}, "ANSFTSMC.fmu: no variable 'k9'"),
    ({"tau[1]": 1.0}, "ANSFTSMC.fmu: tau[1] is output; only parameters and inputs have start values to set"),
    ({"k1": "3"}, "ANSFTSMC.fmu: k1 = '3' is not a Real value"),
    ({"k1": True}, "ANSFTSMC.fmu: k1 = True is not a Real value"),
    ({"switching": 2.0}, "ANSFTSMC.fmu: switching = 2.0 is not an Enumeration value"),
])
def test_values_the_fmu_cannot_take_are_refused_by_name(fmu_dir, tmp_path, values, message):
    with pytest.raises(StartValueError) as error:
        with_start_values(fmu_dir / "ANSFTSMC.fmu", values, tmp_path / "copy.fmu")
    assert str(error.value) == message
    assert not (tmp_path / "copy.fmu").exists()


@pytest.mark.parametrize("content, why", [
    (b"{not json", "Expecting property name enclosed in double quotes"),
    (b"[1, 2]", "it must hold one JSON object, {variable: value}"),
    (json.dumps({"k1": "3"}).encode(), "k1 = '3' is not a Real value"),
    (json.dumps({"tau[1]": 1.0}).encode(), "'tau[1]' is not a parameter or an input of ANSFTSMC"),
])
def test_a_broken_start_values_file_is_an_error_of_the_instance_not_a_crash(copy, tmp_path, content, why):
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(copy) as source, zipfile.ZipFile(broken, "w") as target:
        for item in source.infolist():
            target.writestr(item, content if item.filename == "resources/start_values.json" else source.read(item))
    component, _ = instance(broken, tmp_path)
    try:
        with pytest.raises(FMICallException):
            component.fmu.setupExperiment(startTime=0.0)
        assert any("cannot use resources/start_values.json" in text and why in text
                   for status, text in component.messages), component.messages
    finally:
        component.free()
