"""The registry of models (ansftsmc/models.py) is the one list: the build, the command line's
choices, compare's cases, the cross-check's loops, URDF builds, the committed references and the
tables of FMUs of the README and docs/fmus.md all have exactly its models; a controller is its
folder and its entry, built for the two-link arm and for any URDF robot with the plant's nominal model."""
import os
import re
from pathlib import Path

import pytest

from ansftsmc import models
from ansftsmc.build import ROOT
from ansftsmc.cli import make_parser
from ansftsmc.compare import CASES, PROPOSED
from ansftsmc.cross_check import project_loops, reference_files
from ansftsmc.robots import ROBOT_MODELS
from project_copy import add_registry_entry, copy_project

NAMES = [model.name for model in models.MODELS]


def test_the_build_builds_every_model_and_nothing_else():
    assert list(models.BY_NAME) == NAMES and len(set(NAMES)) == len(NAMES)
    for model in models.MODELS:
        assert ROOT.joinpath(*model.module.split(".")).with_suffix(".py").is_file(), model.name


def test_every_controller_is_a_choice_a_comparison_a_cross_check_loop_and_a_robot_fmu():
    controllers = [m.name for m in models.MODELS if m.role == "controller"]
    assert list(models.CONTROLLERS) == controllers and models.PROPOSED == "ANSFTSMC"
    parser = make_parser()
    subparsers = next(a for a in parser._actions if a.dest == "command").choices
    for command in ("run", "export-ssp", "sweep"):
        option = next(a for a in subparsers[command]._actions if a.dest == "controller")
        assert list(option.choices) == controllers, command
    assert {fmu for fmu, _ in CASES.values()} == {f"{c}.fmu" for c in controllers}
    assert CASES[PROPOSED] == ("ANSFTSMC.fmu", {})
    loops = project_loops()
    assert {swapped for _, swapped in loops} == {()} | {(("controller", f"{c}.fmu"),) for c in controllers[1:]}
    assert [m.name for m in loops[("paper", ())]] == ["TwoLinkArm", "ANSFTSMC", "PaperTrajectory"]
    assert set(ROBOT_MODELS) == {m.robot_suffix for m in models.MODELS}
    assert {suffix for suffix, (_, _, is_controller) in ROBOT_MODELS.items() if is_controller} == set(controllers)


def test_every_model_has_its_committed_cross_check_references():
    for name in NAMES:
        in_csv, ref_csv, ref_opt = reference_files(name)
        assert ref_csv.is_file() and ref_opt.is_file(), name
        if models.BY_NAME[name].role != "reference":
            assert in_csv.is_file(), name        # a plant or a controller has inputs


def test_the_readme_and_the_fmus_page_list_every_model():
    for page, end in (("README.md", "## Documentation"), ("docs/fmus.md", "**`ANSFTSMC.fmu`**")):
        text = (ROOT / page).read_text()
        table = text[text.index("## The FMUs"):text.index(end)]
        rows = re.findall(r"^\| `(\w+)` \| (plant|controller|reference) \|", table, re.MULTILINE)
        assert rows == [(m.name, m.role) for m in models.MODELS], page


def test_the_test_index_names_every_module_and_only_test_files_that_exist():
    index = (ROOT / "docs" / "tests.md").read_text()
    listed = set(re.findall(r"^\| `([\w/]+\.py)` \|", index, re.MULTILINE))
    modules = {str(p.relative_to(ROOT)) for package in ("fmu_common", "fmu_plant", "fmu_controller", "fmu_trajectory",
                                                        "cosim", "fmu_build", "ansftsmc")
               for p in (ROOT / package).rglob("*.py") if p.name != "__init__.py"}
    assert listed == modules
    for name in set(re.findall(r"\btest_\w+", index)):
        assert (ROOT / "tests" / f"{name}.py").is_file(), name


def test_a_robots_fmus_are_classes_that_take_a_robot():
    # the arm and the trajectory of a URDF build are their robot classes (with a ``robot`` the build
    # sets), not the two-link ones; a controller is its controller class, for any plant: the build
    # gives it the plant's nominal model (and RobotController in front for a robot)
    import importlib

    from fmu_controller.sampled import SampledController
    for suffix, (module, class_name, is_controller) in ROBOT_MODELS.items():
        cls = getattr(importlib.import_module(module), class_name)
        if is_controller:
            assert (module, class_name) == (models.BY_NAME[suffix].module, models.BY_NAME[suffix].class_name), suffix
            assert issubclass(cls, SampledController) and cls.nominal_model is None, suffix
            assert "{built_for}" in cls.model_description_template and "two-link" not in cls.model_description_template
        else:
            assert "robot" in vars(cls) and vars(cls)["robot"] is None, suffix


# ---- the controllers: a controller class for any plant, composed with the plant's nominal model ----

#: the paper's controller FMUs, for the two-link arm
PAPER_CONTROLLERS = ("ANSFTSMC", "NSTSMC", "NSFTSMC", "CTC")
#: their model descriptions (:func:`canonical_model_description`) as they were when the controllers'
#: base became one for n joints; written from the FMUs of that time by
#: ``"\n".join(line for c in PAPER_CONTROLLERS for line in canonical_model_description(f"{c}.fmu"))``
PAPER_CONTROLLERS_GOLDEN = Path(__file__).resolve().parent / "golden" / "paper_controllers.txt"
#: the attributes that follow the sources and the version, not what the FMU is
_BUILD_ATTRIBUTES = ("guid", "version", "generationTool")


def canonical_model_description(fmu):
    """The modelDescription.xml of ``fmu``, one line per element (attributes sorted), without the
    attributes of :data:`_BUILD_ATTRIBUTES` and the build's sentence on what the FMU carries."""
    import zipfile
    from xml.etree import ElementTree

    with zipfile.ZipFile(fmu) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    lines = []

    def walk(element, depth):
        attributes = dict(element.attrib)
        if depth == 0:
            for name in _BUILD_ATTRIBUTES:
                attributes.pop(name)
            attributes["description"] = re.sub(r"\. (Self-contained|Lean): .*\Z", "", attributes["description"])
        text = (element.text or "").strip()
        lines.append("  " * depth + element.tag + "".join(f' {k}="{v}"' for k, v in sorted(attributes.items()))
                     + (f" | {text}" if text else ""))
        for child in element:
            walk(child, depth + 1)

    walk(root, 0)
    return lines


def test_the_paper_controller_fmus_are_what_they_were(fmu_dir):
    # every variable (name, value reference, causality, type, unit, start, range, description), the
    # model structure, the units and the description text of the paper's controllers, against the
    # committed record; bug caught: a base made generic that changes a description or a start
    golden = PAPER_CONTROLLERS_GOLDEN.read_text().splitlines()
    starts = [i for i, line in enumerate(golden) if line.startswith("fmiModelDescription ")] + [len(golden)]
    assert len(starts) == len(PAPER_CONTROLLERS) + 1
    for controller, first, end in zip(PAPER_CONTROLLERS, starts, starts[1:]):
        assert f'modelName="{controller}"' in golden[first]
        assert canonical_model_description(fmu_dir / f"{controller}.fmu") == golden[first:end], controller


def test_a_controller_fmu_carries_the_nominal_model_of_its_plant_only(fmu_dir, tmp_path):
    # a controller's two-link FMU has the arm's closed form and nothing of a URDF robot's, a robot's
    # the robot's and nothing of the two-link arm (bug caught: every robot controller shipping
    # two_link_arm/dynamics.py and parameters.py, which it never used)
    import zipfile

    from ansftsmc.build import module_closure
    from ansftsmc.robots import ROBOT_DIR, write_robot_modules, write_two_link_controller

    robot_modules = write_robot_modules(ROBOT_DIR / "ur5.urdf", tmp_path, name="UR5")

    def files(module):
        return {str(path.relative_to(root)) for root, path in module_closure(module, (tmp_path, ROOT))}

    for controller in models.CONTROLLERS:
        entry = models.BY_NAME[controller]
        law = f"{entry.module.rsplit('.', 1)[0].replace('.', '/')}/law.py"
        two_link = files(write_two_link_controller(controller, tmp_path))
        robot = files(robot_modules[f"UR5_{entry.robot_suffix}"])
        assert law in two_link and law in robot, controller
        assert "fmu_plant/two_link_arm/dynamics.py" in two_link, controller
        assert not any(f.startswith("fmu_plant/robot_arm/") for f in two_link), controller
        assert {"fmu_controller/robot.py", "fmu_plant/robot_arm/crba.py"} <= robot, controller
        assert not any(f.startswith("fmu_plant/two_link_arm/") for f in robot), controller
        # and the build makes the two-link FMU of exactly that module
        with zipfile.ZipFile(fmu_dir / f"{controller}.fmu") as archive:
            carried = {name.split("/", 2)[2] for name in archive.namelist()
                       if name.startswith(f"resources/_fmu_{controller}_") and name.endswith(".py")}
        assert carried == two_link | {"__init__.py"}, controller


PD_LAW = '''"""PD control on the nominal model: tau = M0(q)(Kp e + Kd e') + C0 q' + G0, e = q_ref - q."""
from fmu_common.linalg import left_sum


def control_torque(q, dq, q_ref, dq_ref, kp, kd, M0, bias0):
    """``(tau, q - q_ref)``."""
    v = [kp * (r - x) + kd * (dr - dx) for x, dx, r, dr in zip(q, dq, q_ref, dq_ref)]
    return [left_sum(m * a for m, a in zip(row, v)) + b for row, b in zip(M0, bias0)], [x - r for x, r in zip(q, q_ref)]
'''
PD_FMU = '''"""``PD.fmu``: PD control on the nominal model (:mod:`fmu_controller.pd.law`)."""
from fmu_common.slave import positive
from fmu_controller.pd.law import control_torque
from fmu_controller.sampled import SampledController


class PD(SampledController):
    """PD control on the nominal model."""

    model_description_template = "PD control on the nominal model {built_for}; S is the tracking error q - qd"
    torque_parameters = ("Kp", "Kd")
    surface_inputs = ("q[{i}]", "q_ref[{i}]")

    def declare_law(self):
        self.parameter("Kp", 100.0, "InverseSquareTime", "Proportional gain", valid=positive())
        self.parameter("Kd", 20.0, "Frequency", "Derivative gain", valid=positive())

    def read_law_parameters(self):
        self.kp, self.kd = self.value("Kp"), self.value("Kd")

    def law(self, q, dq, q_ref, dq_ref, ddq_ref):
        tau, error = control_torque(q, dq, q_ref, dq_ref, self.kp, self.kd, *self.nominal_terms(q, dq))
        return tau, error, None
'''
PD_ENTRY = '''    Model("PD", "controller", "fmu_controller.pd.fmu", "PD", "PD"),
'''

def add_pd_controller(copy):
    """The PD controller added to the project ``copy`` as docs/fmus.md says: its folder
    (fmu_controller/pd/ with law.py and fmu.py) and one entry in ansftsmc/models.py."""
    folder = copy / "fmu_controller" / "pd"
    folder.mkdir()
    (folder / "__init__.py").write_text('"""PD control on the nominal model."""\n')
    (folder / "law.py").write_text(PD_LAW)
    (folder / "fmu.py").write_text(PD_FMU)
    add_registry_entry(copy, PD_ENTRY)


#: in the copy of the project with the PD controller: build everything as a user would, for the
#: two-link arm and for the UR5, and run both closed loops with PD
PD_RUN = '''
import json, sys
import numpy as np
from fmpy import read_model_description
from ansftsmc.build import build_all
from ansftsmc.paper import load
from ansftsmc.robots import ROBOT_DIR, build_robot
from cosim import simulate

out = sys.argv[1]
built = sorted(build_all(out, log=lambda *_: None, self_contained=False))
built += sorted(build_robot(ROBOT_DIR / "ur5.urdf", out, name="UR5", log=lambda *_: None, self_contained=False))
errors, moves = {}, {}
for scenario, fmu, n, stop_time in (("paper", "PD.fmu", 2, 3.0), ("ur5", "UR5_PD.fmu", 6, 2.0)):
    result = simulate(load(scenario, fmu_dir=out, components={"controller": fmu}).system, stop_time=stop_time)
    late = result["time"] >= stop_time - 1.0    # the last second
    errors[fmu] = max(float(np.max(np.abs(result[f"plant.q[{i}]"] - result[f"reference.q_ref[{i}]"])[late]))
                      for i in range(1, n + 1))
    moves[fmu] = max(float(np.ptp(result[f"reference.q_ref[{i}]"][late])) for i in range(1, n + 1))
print(json.dumps({"built": built, "errors": errors, "moves": moves,
                  "descriptions": {f: read_model_description(f"{out}/{f}").description for f in errors}}))
'''


@pytest.mark.slow   # builds the project's and a robot's FMUs
def test_a_new_controller_is_its_folder_and_one_registry_entry(tmp_path):
    # a PD law added to a copy of the project as docs/fmus.md says (fmu_controller/pd/ with law.py
    # and fmu.py, one entry in ansftsmc/models.py): the build and the URDF build make its FMUs,
    # and it runs in the paper's loop and in the UR5's
    import json
    import subprocess
    import sys

    copy = copy_project(tmp_path / "project")
    add_pd_controller(copy)

    done = subprocess.run([sys.executable, "-c", PD_RUN, str(tmp_path / "fmus")], cwd=copy, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(copy), "PYTHONDONTWRITEBYTECODE": "1"})
    assert done.returncode == 0, done.stderr[-3000:]
    run = json.loads(done.stdout.splitlines()[-1])
    assert {"PD", "UR5_PD"} <= set(run["built"]) and len(run["built"]) == 2 * len(models.MODELS) + 2
    assert run["descriptions"]["PD.fmu"].startswith("PD control on the nominal model for a two-link arm; S is")
    assert run["descriptions"]["UR5_PD.fmu"].startswith(
        "PD control on the nominal model for robot arm ur5 (6 joints), nominal model from its URDF; S is")
    # it tracks: over the last second each joint follows a reference that moves by 0.1 rad or more
    # within a quarter of that (the PD law has no feedforward; the UR5's nominal masses are 80 % of
    # the true ones: 0.05 rad of 0.29, the paper's 0.004 of 0.12)
    for fmu in ("PD.fmu", "UR5_PD.fmu"):
        assert run["moves"][fmu] > 0.1 and run["errors"][fmu] < 0.25 * run["moves"][fmu], (fmu, run)
