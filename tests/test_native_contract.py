"""The native backend's contract on a project that is not ours: a copy of the project whose law is
edited, or which has a controller a test wrote, gives native FMUs that compute what its Python FMUs
compute, bit for bit (float.hex) step by step: the native FMU is traced from the copy's own Python."""
import os
import subprocess
import sys

from fmpy import read_model_description

from ansftsmc.build import build_fmu
from project_copy import copy_project
from test_native_fmu import drive
from test_registry import add_pd_controller

# not marked slow: each test builds two or three FMUs of one two-link controller (~4 s)

#: run in a copy of the project: its controller ``argv[1]`` built as a lean Python FMU and as a native
#: FMU, from the copy's sources (its own ansftsmc, registry and laws)
BUILD_BOTH = '''
import sys
from ansftsmc.build import build_fmu
name, out = sys.argv[1], sys.argv[2]
build_fmu(name, out + "/python", force=True, log=lambda *_: None, self_contained=False)
build_fmu(name, out + "/native", force=True, log=lambda *_: None, native=True)
'''
#: a two-link controller's inputs (each random in +-value before each step) and the steps driven
INPUTS = {"q[1]": 2.0, "q[2]": 2.0, "dq[1]": 3.0, "dq[2]": 3.0, "q_ref[1]": 1.0, "dq_ref[2]": 1.0, "ddq_ref[1]": 1.0}
STEPS = 100


def build_in_copy(copy, name, out):
    """``{"python": path, "native": path}``: ``name``'s FMUs built by the copy's own build in a fresh Python."""
    done = subprocess.run([sys.executable, "-c", BUILD_BOTH, name, str(out)], cwd=copy, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(copy), "PYTHONDONTWRITEBYTECODE": "1"})
    assert done.returncode == 0, done.stderr[-3000:]
    return {kind: out / kind / f"{name}.fmu" for kind in ("python", "native")}


def outputs_of(path):
    return [v.name for v in read_model_description(str(path)).modelVariables if v.causality == "output"]


def edit(path, old, new):
    """Replace the one occurrence of ``old`` in ``path`` by ``new``."""
    text = path.read_text()
    assert text.count(old) == 1, (path, old)
    path.write_text(text.replace(old, new))


def test_a_copy_with_one_law_edited_gives_native_fmus_that_change_as_the_python_fmus(tmp_path):
    # CTC's proportional term made 1.5 times stronger by one edited line of fmu_controller/ctc/law.py:
    # the native FMU of the copy follows the edit (its torque is not the project's) and is the copy's
    # Python FMU to the bit; the tracer saw the edited law, not a law of its own
    copy = copy_project(tmp_path / "project")
    edit(copy / "fmu_controller" / "ctc" / "law.py", "- kp * x1", "- 1.5 * kp * x1")
    edited = build_in_copy(copy, "CTC", tmp_path / "edited")
    unedited = build_fmu("CTC", tmp_path / "unedited", force=True, log=lambda *_: None, native=True)
    outputs = outputs_of(unedited)
    assert outputs_of(edited["native"]) == outputs and {"tau[1]", "tau[2]"} <= set(outputs)
    runs = {kind: drive(path, outputs, INPUTS, {}, STEPS, seed=5)
            for kind, path in (*edited.items(), ("unedited", unedited))}
    assert len(runs["python"]) == STEPS + 1 and runs["native"] == runs["python"]
    tau = [outputs.index("tau[1]"), outputs.index("tau[2]")]
    changed = [i for i, (a, b) in enumerate(zip(runs["native"], runs["unedited"])) if [a[1][k] for k in tau] !=
               [b[1][k] for k in tau]]
    # the torque differs after every step (after initialisation, with every input still 0, it is the same)
    assert changed == list(range(1, STEPS + 1)), changed


def test_a_controller_folder_made_by_a_test_builds_natively_as_its_python_fmu(tmp_path):
    # the PD controller test_registry adds to a copy (its folder and one registry entry, nothing in
    # fmu_build): the copy's build makes its native FMU, which steps as its Python FMU to the bit
    copy = copy_project(tmp_path / "project")
    add_pd_controller(copy)
    built = build_in_copy(copy, "PD", tmp_path / "fmus")
    outputs = outputs_of(built["python"])
    assert outputs_of(built["native"]) == outputs and {"tau[1]", "tau[2]"} <= set(outputs)
    runs = [drive(built[kind], outputs, INPUTS, {"Kp": 80.0}, STEPS, seed=7) for kind in ("python", "native")]
    assert len(runs[0]) == STEPS + 1 and runs[0] == runs[1]
    tau = outputs.index("tau[1]")
    assert len({values[tau] for _, values in runs[0]}) > STEPS // 2   # PD's torque, not a constant


def test_the_models_code_sums_with_left_sum_not_the_builtin_sum():
    # Python 3.12's sum() of floats is compensated: a model summing with it computes other bits on 3.12
    # than on 3.11 and cannot be traced there (fmu_build/native/trace.py refuses it); the models'
    # sums are fmu_common.linalg.left_sum, a left fold on every version. fmu_plant/robot_arm is left
    # out: its parameters do not trace yet (fmu_build/native/README.md, "URDF robots")
    import ast
    from ansftsmc.build import ROOT, RUNTIME_PACKAGES

    calls = []
    for package in RUNTIME_PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.is_relative_to(ROOT / "fmu_plant" / "robot_arm"):
                continue
            calls += [f"{path.relative_to(ROOT)}:{node.lineno}" for node in ast.walk(ast.parse(path.read_text()))
                      if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "sum"]
    assert calls == []
