"""Your own trajectory: a step of joint 2 with the chattering-free law (39), in a hand-written fmpy loop.

Run from the project folder after ``ansftsmc build``:  python examples/step_reference.py
"""
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def load(path, name, integers=None):
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in (integers or {}).items():
        fmu.setInteger([vr[name]], [value])
    fmu.exitInitializationMode()
    return fmu, vr


def main(fmu_dir="build/fmus", stop_time=6.0, h=1e-3):
    controller, cvr = load(f"{fmu_dir}/ANSFTSMC.fmu", "controller", {"switching": 2})   # tanh, law (39)
    arm, avr = load(f"{fmu_dir}/TwoLinkArm.fmu", "arm")
    inputs = [cvr[n] for n in ("q_ref[1]", "q_ref[2]", "dq_ref[1]", "dq_ref[2]", "ddq_ref[1]", "ddq_ref[2]",
                               "q[1]", "q[2]", "dq[1]", "dq[2]")]
    state = [avr[n] for n in ("q[1]", "q[2]", "dq[1]", "dq[2]")]
    settled = None
    for k in range(int(round(stop_time / h))):
        t = k * h
        q2_ref = 0.5 if t < 2.0 else 1.0                 # a step of 0.5 rad at t = 2 s
        q = arm.getReal(state)
        if t >= 2.0 and settled is None and abs(q[1] - 1.0) < 0.05:
            settled = t - 2.0
        controller.setReal(inputs, [1.0, q2_ref, 0.0, 0.0, 0.0, 0.0] + q)
        controller.doStep(t, h)
        arm.setReal([avr["tau[1]"], avr["tau[2]"]], controller.getReal([cvr["tau[1]"], cvr["tau[2]"]]))
        arm.doStep(t, h)
    q1, q2, _, _ = arm.getReal(state)
    print(f"step of joint 2 at t = 2 s: within 0.05 rad after {settled:.3f} s; at t = {stop_time:g} s"
          f" e2 = {q2 - 1.0:+.2e} rad, e1 = {q1 - 1.0:+.2e} rad")
    for fmu in (controller, arm):
        fmu.terminate()
        fmu.freeInstance()


if __name__ == "__main__":
    main(*sys.argv[1:2])
