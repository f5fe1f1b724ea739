"""cosim on FMUs that are not the project's: two small C FMUs (tests/c_fmu/ramp_integrator.c), a
ramp y = rate t feeding an integrator x' = u, whose exchanges give closed forms for each master."""
import shutil
import subprocess
import zipfile

import fmpy
import numpy as np
import pytest

from cosim import System, simulate

VARIABLES = {
    "Ramp": '''    <ScalarVariable name="y" valueReference="0" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="rate" valueReference="1" causality="parameter" variability="fixed" initial="exact">
      <Real start="1.0"/>
    </ScalarVariable>''',
    "Integrator": '''    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous" initial="exact">
      <Real start="0.0"/>
    </ScalarVariable>''',
}
OUTPUT_INDEX = {"Ramp": 1, "Integrator": 2}
DEPENDENCIES = {"Ramp": ' dependencies="2"', "Integrator": ""}


def model_description(model):
    index = OUTPUT_INDEX[model]
    return f'''<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{model}" guid="{{cosim-test-{model}}}" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{model}" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
{VARIABLES[model]}
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="{index}"{DEPENDENCIES[model] if model == "Ramp" else ""}/></Outputs>
    <InitialUnknowns><Unknown index="{index}"{DEPENDENCIES[model]}/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
'''


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("c_fmus")
    compiler = shutil.which("gcc") or shutil.which("cc")
    assert compiler, "a C compiler is needed for the cosim tests"
    source = __import__("pathlib").Path(__file__).resolve().parent / "c_fmu" / "ramp_integrator.c"
    paths = {}
    for model, define in (("Ramp", "RAMP"), ("Integrator", "INTEGRATOR")):
        binary = folder / f"{model}.so"
        subprocess.run([compiler, "-shared", "-fPIC", "-O1", "-Wall", f"-D{define}", "-o", str(binary), str(source),
                        f"-I{__import__('pathlib').Path(fmpy.__file__).parent / 'c-code'}"], check=True)
        path = folder / f"{model}.fmu"
        with zipfile.ZipFile(path, "w") as archive:
            archive.writestr("modelDescription.xml", model_description(model))
            archive.write(binary, f"binaries/linux64/{model}.so")
        paths[model] = str(path)
    return paths


def system(fmus, order=None):
    return System(components={"ramp": fmus["Ramp"], "integ": fmus["Integrator"]},
                  connections=[("ramp.y", "integ.u")], order=order, record=["ramp.y", "integ.x"])


@pytest.mark.parametrize("master, order, shift", [("gauss-seidel", None, 1), ("jacobi", None, 0),
                                                  ("gauss-seidel", ["integ", "ramp"], 0)])
def test_each_master_exchanges_as_documented(fmus, master, order, shift):
    # Gauss-Seidel, ramp first: the integrator steps on y(t_{k+1}); Jacobi, or the integrator first:
    # on y(t_k).  So x_N = rate h^2 (N (N - 1) / 2 + shift N)
    h, n, rate = 0.125, 16, 3.0
    result = simulate(system(fmus, order), stop_time=n * h, step_size=h, master=master,
                      parameters={"ramp": {"rate": rate}})
    k = np.arange(n + 1)
    np.testing.assert_array_equal(result["time"], k * h)
    np.testing.assert_array_equal(result["ramp.y"], rate * k * h)
    np.testing.assert_allclose(result["integ.x"], rate * h * h * (k * (k - 1) / 2 + shift * k), rtol=1e-15,
                               atol=0)


def test_the_system_parameters_and_a_run_override(fmus):
    base = system(fmus)
    base.parameters = {"ramp": {"rate": 2.0}}
    assert simulate(base, stop_time=1.0, step_size=0.5)["ramp.y"][-1] == 2.0
    assert simulate(base, stop_time=1.0, step_size=0.5, parameters={"ramp": {"rate": 5.0}})["ramp.y"][-1] == 5.0


@pytest.mark.parametrize("declared, expected", [(None, ["last", "ramp", "integ"]), ("", ["last", "integ", "ramp"])])
def test_the_archive_lists_a_component_after_those_its_initial_outputs_need(fmus, tmp_path, declared, expected):
    # ramp -> integ -> last. An InitialUnknown without dependencies depends on every known (FMI 2.0,
    # 2.2.8): integ's x on u, so integ after the ramp; with dependencies="" on none: the step order stays
    from fmpy import read_model_description

    from cosim.ssp import initialization_order
    text = model_description("Integrator")
    if declared is not None:
        text = text.replace('<InitialUnknowns><Unknown index="2"/>',
                            f'<InitialUnknowns><Unknown index="2" dependencies="{declared}"/>')
    (tmp_path / "integrator.xml").write_text(text)
    integrator = read_model_description(str(tmp_path / "integrator.xml"))
    chain = System(components={"last": fmus["Integrator"], "integ": fmus["Integrator"], "ramp": fmus["Ramp"]},
                   connections=[("ramp.y", "integ.u"), ("integ.x", "last.u")])
    descriptions = {"ramp": read_model_description(fmus["Ramp"]), "integ": integrator, "last": integrator}
    assert initialization_order(chain, descriptions) == expected


def test_the_archive_order_reads_structured_names_and_each_connection():
    # FMI 2.0 structured names hold dots ("bus.y"): a connection end is the component, then
    # everything after the first dot (as cosim.system.split_name reads it). Each connection counts on
    # its own: c needs b through b.out.x on its in.u, not a through a.out.y on its in.v, on which
    # c's initial output does not depend.
    from types import SimpleNamespace

    from cosim.ssp import initialization_order

    def described(**unknowns):
        return SimpleNamespace(initialUnknowns=[
            SimpleNamespace(variable=SimpleNamespace(name=name),
                            dependencies=None if known is None else [SimpleNamespace(name=k) for k in known])
            for name, known in unknowns.items()])

    chain = System(components={"c": "c.fmu", "b": "b.fmu", "a": "a.fmu"},
                   connections=[("a.out.y", "b.in.u"), ("b.out.x", "c.in.u"), ("a.out.y", "c.in.v")])
    descriptions = {"a": described(**{"out.y": None}), "b": described(**{"out.x": ["in.u"]}),
                    "c": described(**{"out.z": ["in.u", "in.v"]})}
    # c's out.z feeds nobody: c needs nothing at initialisation; b needs a
    assert initialization_order(chain, descriptions) == ["c", "a", "b"]
    chain.connections.append(("c.out.z", "a.in.w"))          # now c's initial output is used, and needs b
    descriptions["c"] = described(**{"out.z": ["in.u"]})
    descriptions["a"] = described(**{"out.y": []})           # dependencies="": on no input
    assert initialization_order(chain, descriptions) == ["a", "b", "c"]
