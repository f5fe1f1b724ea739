"""A URDF robot's native FMUs (the UR5's) against their Python twins, the independent reference: each FMU bit
for bit (float.hex) step by step, the same errors and messages, the state replayed, and the closed UR5 loop
over its whole run."""
import ctypes
import math

import numpy as np
import pytest
from fmpy import read_model_description

from ansftsmc.paper import load
from ansftsmc.robots import build_robot, shipped_urdf
from cosim import simulate
from fmi_helpers import OK, WARNING, Instance
from test_native_fmu import drive, hexes, messages_of

pytestmark = pytest.mark.slow      # the UR5's six native FMUs take about two minutes to build

MODELS = ("Arm", "Trajectory", "CTC", "ANSFTSMC", "NSTSMC", "NSFTSMC")


@pytest.fixture(scope="module")
def ur5(tmp_path_factory):
    """{"python": folder, "native": folder} of the UR5's FMUs (UR5_Arm.fmu, ...)."""
    folders = {}
    for kind in ("python", "native"):
        folders[kind] = tmp_path_factory.mktemp(f"ur5_{kind}")
        build_robot(shipped_urdf("ur5"), folders[kind], name="UR5", log=lambda *_: None, self_contained=False,
                    native=kind == "native")
    return folders


def outputs_of(path):
    return [v.name for v in read_model_description(str(path)).modelVariables if v.causality == "output"]


JOINT_INPUTS = {"q": 2.0, "dq": 3.0, "q_ref": 2.0, "dq_ref": 1.0, "ddq_ref": 1.0}
#: per model: its random inputs (name: bound) and parameter sets.  The controllers': the paper's, a heavier
#: nominal model, massless bodies (the generated dynamics do not apply: the generic algorithms), a subnormal
#: mass.  The arm's: friction (the torque changes on the sign of q'), a massless body, small sub-steps, a start
#: in motion
CASES = {
    "Arm": ({f"tau[{i}]": 60.0 for i in range(1, 7)},
            [{}, {"damping[2]": 0.5, "friction[3]": 2.0, "friction[1]": 0.3}, {"mass[3]": 0.0},
             {"max_internal_step": 1e-4, "q_start[2]": 1.0, "dq_start[1]": 3.0}, {"mass[5]": 0.0, "armature[5]": 0.2}]),
    "Trajectory": ({}, [{"move_start": 0.05, "duration": 0.2, "q_goal[2]": 1.0, "q_goal[6]": -0.5,
                         "amplitude[3]": 0.1}]),
    "controllers": ({f"{k}[{i}]": bound for k, bound in JOINT_INPUTS.items() for i in range(1, 7)},
                    [{}, {"mass_scale": 0.8, "mass[2]": 3.0, "armature[1]": 0.1, "gravity[1]": 1.0},
                     {"mass[3]": 0.0}, {"mass[1]": 0.0, "mass[6]": 0.0, "mass_scale": 1.3}, {"mass[4]": 1e-310}]),
}


@pytest.mark.parametrize("model", MODELS)
def test_each_native_fmu_steps_as_its_python_twin_to_the_bit(ur5, model):
    paths = [ur5[kind] / f"UR5_{model}.fmu" for kind in ("python", "native")]
    outputs = outputs_of(paths[0])
    assert outputs == outputs_of(paths[1])
    inputs, parameter_sets = CASES.get(model, CASES["controllers"])
    stepped = 0
    for parameters in parameter_sets:
        calls = [lambda i: i.status("fmi2EnterInitializationMode"), lambda i, p=parameters: i.set_real(p),
                 lambda i: i.status("fmi2ExitInitializationMode")]
        python, native = (messages_of(path, calls) for path in paths)
        assert python == native, parameters
        if python[0][2] not in (OK, WARNING):   # refused (NSTSMC: two massless bodies make M0 singular)
            continue
        runs = [drive(path, outputs, inputs, parameters, 120, seed=3) for path in paths]
        assert len(runs[0]) == 121 and runs[0] == runs[1], parameters
        stepped += 1
    assert stepped >= len(parameter_sets) - 1


def test_each_native_fmu_is_at_most_300_kb(ur5):
    # the budget of a native FMU: the dynamics, the nominal model, the law and the linear algebra are one C
    # function each (fmu_build/native/outline.py), called by every RK4 stage, variant, init and step
    sizes = {model: (ur5["native"] / f"UR5_{model}.fmu").stat().st_size for model in MODELS}
    assert max(sizes.values()) <= 300_000, sizes


#: parameters the model refuses (checked by the rebuilt robot model: not the declared ranges)
REFUSED = {
    "controllers": [{"gravity[2]": math.inf}, {"mass[2]": math.nan}, {"mass[3]": 1e308, "mass_scale": 1e10},
                    {"damping[1]": math.inf}],
    # a singular M(q): the wrist's body massless and without armature; a gravity that is not finite
    "Arm": [{"mass[6]": 0.0, "armature[6]": 0.0}, {"gravity[3]": -math.inf}],
}


@pytest.mark.parametrize("model", ["Arm", "CTC", "NSTSMC"])
def test_parameters_the_model_refuses_are_reported_as_by_the_python_twin(ur5, model):
    paths = [ur5[kind] / f"UR5_{model}.fmu" for kind in ("python", "native")]
    for parameters in REFUSED.get(model, REFUSED["controllers"]):
        calls = [lambda i: i.status("fmi2EnterInitializationMode"), lambda i, p=parameters: i.set_real(p),
                 lambda i: i.status("fmi2ExitInitializationMode"), lambda i: i.do_step(0.0, 1e-3)]
        python, native = (messages_of(path, calls) for path in paths)
        assert python == native, parameters
        assert python[0][2] != OK and python[1], parameters     # refused, with a message
    if model == "CTC":   # the plumbing's check (gravity declares no range) and the model's own raise
        for parameters, message in (({"gravity[2]": math.inf}, "parameter gravity[2] = inf is not a finite number"),
                                    ({"mass[3]": 1e308, "mass_scale": 1e10}, "fmi2ExitInitializationMode failed:"
                                     " ValueError(\"mass of body 'forearm_link': expected a finite number, got inf\")")):
            refused = messages_of(paths[1], [lambda i: i.status("fmi2EnterInitializationMode"),
                                             lambda i, p=parameters: i.set_real(p),
                                             lambda i: i.status("fmi2ExitInitializationMode")])
            assert refused[1] == [message], parameters


def test_a_diverging_arm_fails_at_the_same_step_with_the_same_message(ur5):
    # torques far too large: the state overflows within a few steps; the generated dynamics give up, the
    # generic algorithm redoes the step and says what is wrong (checks inside the sub-step loop)
    paths = [ur5[kind] / "UR5_Arm.fmu" for kind in ("python", "native")]
    messages = set()
    for torque in (1e5, 1e8, 1e12, 1e150, -1e307):   # non-finite after 8 steps, diverged in the 2nd, ...
        runs = [drive(path, outputs_of(paths[0]), {}, {f"tau[{i}]": torque for i in (1, 3)} | {"mass[4]": 1e-3},
                      60, seed=4) for path in paths]
        assert runs[0] == runs[1], torque
        assert isinstance(runs[0][-1], list) and runs[0][-1], torque     # it failed, with its message
        messages.add(runs[0][-1][0].split(" at t = ")[0].split(" in the step")[0])
    assert messages == {"the arm state became non-finite", "the closed loop diverged"}


def test_the_arms_state_is_replayed_to_the_bit(ur5):
    # fmi2GetFMUstate after some steps, more steps, fmi2SetFMUstate, the same steps again: the same outputs
    # (the native FMU reads its parameters again, as the Python FMU does)
    names = outputs_of(ur5["python"] / "UR5_Arm.fmu")
    replays = []
    for kind in ("python", "native"):
        instance = Instance(ur5[kind] / "UR5_Arm.fmu")
        try:
            assert instance.initialize({"damping[2]": 0.2, "tau[2]": 5.0}) == OK
            for k in range(10):
                assert instance.do_step(k * 1e-3, 1e-3) == OK
            state = instance.get_state()
            first = []
            for k in range(10, 20):
                assert instance.do_step(k * 1e-3, 1e-3) == OK
                first.append(hexes(instance.get_real(names)[1]))
            assert instance.status("fmi2SetFMUstate", state) == OK
            again = []
            for k in range(10, 20):
                assert instance.do_step(k * 1e-3, 1e-3) == OK
                again.append(hexes(instance.get_real(names)[1]))
            assert instance.status("fmi2FreeFMUstate", ctypes.byref(state)) == OK
        finally:
            instance.free()
        assert first == again, kind
        replays.append(first)
    assert replays[0] == replays[1]


def test_the_closed_ur5_loop_of_native_fmus_is_the_python_loop_to_the_bit(ur5):
    # the UR5 scenario (ANSFTSMC tracking the move, 6 s) through the project's master: every recorded column
    results = []
    for kind in ("python", "native"):
        scenario = load("ur5", fmu_dir=ur5[kind])
        results.append(simulate(scenario.system, stop_time=scenario.stop_time, step_size=scenario.step_size,
                                master=scenario.master))
    python, native = results
    assert python.dtype == native.dtype and len(python) == len(native) > 1000
    for name in python.dtype.names:
        assert np.array_equal(python[name], native[name]), name
