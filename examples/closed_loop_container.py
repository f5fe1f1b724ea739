"""The closed loop as one FMU: an FMU Manipulation Toolbox container of the exported archive.

Run from the project folder after ``ansftsmc build``:  python examples/closed_loop_container.py
(needs ``pip install fmu-manipulation-toolbox``). It exports the paper loop with a heavier arm,
packs it into one FMU with an FMI 2.0 interface (``-fmi 3`` gives FMI 3.0), runs that in fmpy and
compares it with our Jacobi master, the master the container's schedule is.
"""
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

from ansftsmc.paper import load
from cosim import simulate

SIGNALS = ["plant.q[1]", "plant.q[2]", "controller.tau[1]", "controller.tau[2]"]


def main(fmu_dir="build/fmus", stop_time=3.0):
    folder = Path(tempfile.mkdtemp(prefix="container_"))
    settings = ["--set", "plant.m2=1.8"]
    subprocess.run([sys.executable, "-m", "ansftsmc", "export-ssp", "paper", "-o", str(folder / "heavy.ssp"),
                    "--build-dir", fmu_dir, "-q", *settings], check=True)
    fmucontainer = shutil.which("fmucontainer") or str(Path(sys.executable).parent / "fmucontainer")
    subprocess.run([fmucontainer, "-container", "heavy.ssp:0.001", "-fmi", "2"], cwd=folder, check=True,
                   capture_output=True)
    # the container's variables are the connections, named component.variable
    result = simulate_fmu(str(folder / "heavy.fmu"), stop_time=stop_time, step_size=1e-3, output_interval=1e-3,
                          output=SIGNALS)
    scenario = load("paper", fmu_dir=fmu_dir, overrides={"plant": {"m2": 1.8}})
    ours = simulate(scenario.system, stop_time=stop_time, step_size=1e-3, master="jacobi")
    difference = max(np.abs(result[name] - ours[name]).max() for name in SIGNALS[:2])
    print(f"heavy.fmu (FMI 2.0 container): q[2](t = {stop_time:g} s) = {result['plant.q[2]'][-1]:.6f} rad")
    print(f"largest difference of q from our Jacobi master: {difference:.1e} rad")
    shutil.rmtree(folder)


if __name__ == "__main__":
    main(*sys.argv[1:])
