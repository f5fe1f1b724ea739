"""Drive ANSFTSMC.fmu and TwoLinkArm.fmu from a plain fmpy loop, with your own reference.

Run from the project folder after ``ansftsmc build``:  python examples/own_fmpy_loop.py
"""
import math
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def load(path, name):
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def main(fmu_dir="build/fmus", stop_time=5.0, h=1e-3):
    controller, cvr = load(f"{fmu_dir}/ANSFTSMC.fmu", "controller")
    arm, avr = load(f"{fmu_dir}/TwoLinkArm.fmu", "arm")
    controller.setInteger([cvr["switching"]], [2])        # tanh, law (39)
    arm.setReal([avr["m2"]], [1.8])                       # a heavier arm than the nominal model
    controller.exitInitializationMode()
    arm.exitInitializationMode()
    inputs = [cvr[n] for n in ("q_ref[1]", "q_ref[2]", "dq_ref[1]", "dq_ref[2]", "ddq_ref[1]", "ddq_ref[2]",
                               "q[1]", "q[2]", "dq[1]", "dq[2]")]
    state = [avr[n] for n in ("q[1]", "q[2]", "dq[1]", "dq[2]")]
    tau_out, tau_in = [cvr["tau[1]"], cvr["tau[2]"]], [avr["tau[1]"], avr["tau[2]"]]
    for k in range(int(round(stop_time / h))):
        t = k * h
        # your own reference: a slow sine on joint 1, a constant on joint 2
        ref = [1.0 + 0.3 * math.sin(t), 1.0, 0.3 * math.cos(t), 0.0, -0.3 * math.sin(t), 0.0]
        controller.setReal(inputs, ref + arm.getReal(state))   # values at t_k ...
        controller.doStep(t, h)                                 # ... give tau_k
        arm.setReal(tau_in, controller.getReal(tau_out))
        arm.doStep(t, h)                                        # arm integrates [t_k, t_k + h]
    q1, q2, _, _ = arm.getReal(state)
    t = stop_time
    print(f"t = {t:.1f} s: e1 = {q1 - (1.0 + 0.3 * math.sin(t)):+.2e} rad, e2 = {q2 - 1.0:+.2e} rad")
    for fmu in (controller, arm):
        fmu.terminate()
        fmu.freeInstance()


if __name__ == "__main__":
    main(*sys.argv[1:2])
