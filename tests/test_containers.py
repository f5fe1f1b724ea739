"""FMU containers of the FMU Manipulation Toolbox (``fmucontainer``, from the package index) built
from the archives of ``ansftsmc export-ssp``, FMI 2.0 and FMI 3.0 interfaces: each must equal our
Jacobi master (``initial_exchange=True``, the master libcosim, Ecos and OMSimulator match).

The container (toolbox 2.0, container/container.c) initialises the FMUs in the topological order
of their connections, giving each its connected inputs from the outputs read so far, and cuts a
loop before its first FMU in the archive; then it steps every FMU from the outputs of the step
before. ``export-ssp`` writes the components in their initialisation order (the plant, whose
initial angles need no torque, before the controller) and the parameters into the FMUs' start
values (the container reads no ``.ssv``)."""
import csv
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu

from ansftsmc.paper import load
from cosim import simulate
from no_python import namespaces_available, without_python

pytestmark = pytest.mark.slow   # FMU containers built and run

C_HOSTS = {2: Path(__file__).resolve().parent / "c_host" / "fmi2_csv_host.c",     # fmuCheck's calling sequence
           3: Path(__file__).resolve().parent / "c_host" / "fmi3_cs_host.c"}     # fmusim's
CASES = {
    "paper": {"stop_time": 10.0, "cli": []},
    "NSFTSMC": {"stop_time": 3.0, "cli": ["--controller", "NSFTSMC"], "components": {"controller": "NSFTSMC.fmu"}},
    "tanh, m2=1.8": {"stop_time": 3.0, "cli": ["--set", "controller.switching=tanh", "--set", "plant.m2=1.8"],
                     "overrides": {"controller": {"switching": "tanh"}, "plant": {"m2": 1.8}}},
    "ur5": {"stop_time": 1.0, "cli": [], "scenario": "ur5"},
}


def joints(case):
    return 6 if case == "ur5" else 2


def record(case):
    n = joints(case)
    return [f"plant.q[{i}]" for i in range(1, n + 1)] + [f"controller.tau[{i}]" for i in range(1, n + 1)]


@pytest.fixture(scope="module")
def build_dir(fmu_dir, tmp_path_factory):
    """The session's FMUs, in a folder where the command line may add the UR5's."""
    folder = tmp_path_factory.mktemp("container_fmus")
    for fmu in Path(fmu_dir).glob("*.fmu"):
        shutil.copy(fmu, folder)
    return folder


def fmucontainer():
    tool = shutil.which("fmucontainer") or str(Path(sys.executable).parent / "fmucontainer")
    assert Path(tool).exists(), "fmucontainer is missing: pip install fmu-manipulation-toolbox (the test extra)"
    return tool


def container(build_dir, folder, case, fmi_version, cli=None):
    """``export-ssp`` of the case (or of the paper loop with ``cli``), then ``fmucontainer -container
    loop.ssp:0.001 -fmi N``: the container's path and the toolbox's log."""
    settings = CASES.get(case, {})
    folder.mkdir(parents=True, exist_ok=True)
    done = subprocess.run([sys.executable, "-m", "ansftsmc", "export-ssp", settings.get("scenario", "paper"),
                           "-o", str(folder / "loop.ssp"), "--build-dir", str(build_dir), "-q",
                           *(settings["cli"] if cli is None else cli)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    done = subprocess.run([fmucontainer(), "-container", "loop.ssp:0.001", "-fmi", str(fmi_version)],
                          cwd=folder, capture_output=True, text=True)
    assert done.returncode == 0 and (folder / "loop.fmu").exists(), done.stdout + done.stderr
    return folder / "loop.fmu", done.stdout + done.stderr


@pytest.fixture(scope="module")
def ours(build_dir):
    results = {}

    def get(case, master="jacobi"):
        if (case, master) not in results:
            settings = CASES[case]
            scenario = load(settings.get("scenario", "paper"), fmu_dir=build_dir,
                            overrides=settings.get("overrides"), components=settings.get("components"))
            scenario.system.record = record(case)
            results[case, master] = simulate(scenario.system, stop_time=settings["stop_time"], step_size=1e-3,
                                             master=master, initial_exchange=True)
        return results[case, master]
    return get


def assert_equal_runs(result, expected, case):
    assert len(result) == len(expected) == round(CASES[case]["stop_time"] / 1e-3) + 1
    np.testing.assert_allclose(result["time"], expected["time"], rtol=0, atol=1e-9)
    for name in record(case):
        np.testing.assert_allclose(result[name], expected[name], rtol=0, atol=1e-9 if ".q[" in name else 1e-6,
                                   err_msg=name)


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_container_in_fmpy_equals_our_jacobi_master(build_dir, tmp_path, ours, case, fmi_version):
    fmu, log = container(build_dir, tmp_path, case, fmi_version)
    description = read_model_description(str(fmu))
    assert description.fmiVersion == f"{fmi_version}.0"
    assert "initialized without the values its inputs get from the loop" in log   # the loop is cut ...
    assert "embedded FMU 'plant.fmu'" in log                                      # ... at the plant
    result = simulate_fmu(str(fmu), stop_time=CASES[case]["stop_time"], step_size=1e-3, output_interval=1e-3,
                          output=record(case))
    assert_equal_runs(result, ours(case), case)
    if case == "tanh, m2=1.8":
        # the parameters arrived: law (39) and the heavier arm give another trajectory than the paper's
        paper = ours("paper")[: len(result)]
        assert np.abs(result["plant.q[2]"] - paper["plant.q[2]"]).max() > 1e-2
        assert np.abs(np.diff(result["controller.tau[1]"])).sum() < 0.1 * np.abs(np.diff(paper["controller.tau[1]"])).sum()


def run_in_c_host_without_python(fmu, fmi_version, names, folder, stop_time):
    """``fmu`` run from 0 to ``stop_time`` (step 1e-3, no inputs) in the C host of its FMI version, with
    every Python of this machine hidden: {"time" and each of ``names``: array}."""
    assert namespaces_available() is None, namespaces_available()
    source = C_HOSTS[fmi_version]
    host = folder / source.stem
    subprocess.run([shutil.which("gcc") or shutil.which("cc"), "-O1", "-Wall", "-Werror", "-o", str(host), str(source),
                    f"-I{Path(__import__('fmpy').__file__).parent / 'c-code'}", "-ldl"], check=True)
    description = read_model_description(str(fmu))
    vrs = {v.name: v.valueReference for v in description.modelVariables}
    unzipped = extract(str(fmu), unzipdir=str(folder / "unzipped"))
    arguments = [unzipped, description.coSimulation.modelIdentifier, description.guid, 0.0, stop_time, 1e-3]
    if fmi_version == 2:
        arguments += ["-", folder / "out.csv", *(f"out:{n}={vrs[n]}" for n in names)]
    else:
        arguments += [folder / "out.csv", *(f"{n}={vrs[n]}" for n in names)]
    done = subprocess.run(without_python([host, *arguments]), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    rows = list(csv.reader((folder / "out.csv").read_text().splitlines()))
    return {name: np.array([float(row[i]) for row in rows[1:]]) for i, name in enumerate(rows[0])}


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_container_in_a_c_host_without_python_equals_our_jacobi_master(build_dir, tmp_path, ours, fmi_version):
    fmu, _ = container(build_dir, tmp_path, "paper", fmi_version)
    names = record("paper")
    data = run_in_c_host_without_python(fmu, fmi_version, names, tmp_path, 10.0)
    expected = ours("paper")
    np.testing.assert_allclose(data["time"], expected["time"], rtol=0, atol=1e-9)
    for name in names:
        np.testing.assert_allclose(data[name], expected[name], rtol=0, atol=1e-9 if ".q[" in name else 1e-6,
                                   err_msg=name)


def test_archive_lists_the_plant_before_the_controller_and_its_fmus_carry_the_parameters(build_dir, tmp_path):
    container(build_dir, tmp_path, "tanh, m2=1.8", 2)
    with zipfile.ZipFile(tmp_path / "loop.ssp") as archive:
        ssd = archive.read("SystemStructure.ssd").decode()
        plant = archive.read("resources/plant.fmu")
    order = [name for name in ("plant", "reference", "controller") if f'Component name="{name}"' in ssd]
    assert sorted(ssd.index(f'Component name="{n}"') for n in order) == [ssd.index(f'Component name="{n}"')
                                                                        for n in ("plant", "reference", "controller")]
    assert 'order="controller plant reference"' in ssd        # the step order of Gauss-Seidel stays the scenario's
    (tmp_path / "plant.fmu").write_bytes(plant)
    m2 = next(v for v in read_model_description(str(tmp_path / "plant.fmu")).modelVariables if v.name == "m2")
    assert float(m2.start) == 1.8


def test_an_fmu_error_in_the_container_is_an_error_with_the_fmus_message(build_dir, tmp_path):
    fmu, _ = container(build_dir, tmp_path, None, 2, cli=["--set", "controller.a=0.9"])
    messages = []
    with pytest.raises(Exception, match="fmi2ExitInitializationMode failed with status 3"):
        simulate_fmu(str(fmu), stop_time=1.0, step_size=1e-3, output=["plant.q[1]"],
                     logger=lambda *args: messages.append((args[2], args[4].decode())))
    assert (3, "controller.fmu: parameter a = 0.9 is out of range; it must lie in (1.0, inf)") in messages
