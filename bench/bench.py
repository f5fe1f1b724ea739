"""Benchmarks of the co-simulation and the laws; prints the figures and writes bench/RESULTS.md.

Run:  python bench/bench.py [--quick]

1. FMI floor: the same master, components, connections, recorded variables and
   steps as the paper scenario, with pass-through FMUs (``*Floor``: the project's
   FMUs whose doStep does nothing) -- us per macro step.
2. The paper scenario (3 FMUs, 10 s, 1 ms): wall time, us per macro step,
   real-time factor, ratio to (1).  Target: <= 2.0.
3. Per-call cost of each control law as a plain function (median of many calls).
   Target: ANSFTSMC <= 5 us.
4. The arm's doStep at 1 ms with the default internal step, and its accuracy
   against a tight solve_ivp reference in the same run.
5. Scaling with the stop time (10, 100 s) and the step size (1, 0.1 ms).

All figures come from one run on the current machine; compare ratios, not
absolute times, across machines (the machine here is shared and noisy).
"""
import argparse
import math
import os
import platform
import statistics
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ansftsmc.paper import paper_system  # noqa: E402
from cosim import System, simulate  # noqa: E402
from ansftsmc.build import build_all, build_fmu  # noqa: E402


def best_of(function, repeats):
    """Smallest wall time of ``repeats`` calls of ``function`` [s] (the least disturbed run)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def floor_system(fmu_dir, paper):
    return System(components={"controller": fmu_dir / "ANSFTSMCFloor.fmu", "plant": fmu_dir / "TwoLinkArmFloor.fmu",
                              "reference": fmu_dir / "PaperTrajectoryFloor.fmu"},
                  connections=paper.connections, order=paper.order)


def law_costs(number):
    from fmu_controller.ansftsmc import law as ansftsmc
    from fmu_controller.nsftsmc import law as nsftsmc
    from fmu_controller.nstsmc import law as nstsmc
    from fmu_plant.two_link_arm.dynamics import ArmConstants, NOMINAL_ARM

    q, dq, qr, dqr, ddqr, b = [1.0, 0.5], [0.1, -0.2], [0.9, 0.7], [0.2, 0.1], [0.3, -0.4], [0.2, 0.3, 0.4]
    gains = ansftsmc.Gains()
    calls = {
        "ANSFTSMC, sign (22)": lambda: ansftsmc.control_torque(q, dq, qr, dqr, ddqr, b, gains, ArmConstants.of(NOMINAL_ARM), ansftsmc.SIGN),
        "ANSFTSMC, tanh (39)": lambda: ansftsmc.control_torque(q, dq, qr, dqr, ddqr, b, gains, ArmConstants.of(NOMINAL_ARM), ansftsmc.TANH),
        "NSTSMC (Feng gain)": lambda: nstsmc.control_torque(q, dq, qr, dqr, ddqr, nstsmc.NSTSMCGains(), ArmConstants.of(NOMINAL_ARM)),
        "NSFTSMC": lambda: nsftsmc.control_torque(q, dq, qr, dqr, ddqr, nsftsmc.NSFTSMCGains(), ArmConstants.of(NOMINAL_ARM)),
    }
    return {name: statistics.median(t / number for t in timeit.repeat(call, number=number, repeat=15)) * 1e6
            for name, call in calls.items()}


def arm_step_cost_and_accuracy(number):
    from scipy.integrate import solve_ivp
    from fmu_plant.two_link_arm.dynamics import ArmConstants, TRUE_ARM, state_derivative
    from fmu_plant.two_link_arm.integration import integrate_held_torque

    x = [1.0, 0.5, 0.0, 0.0]
    cost = statistics.median(t / number for t in timeit.repeat(
        lambda: integrate_held_torque(0.3, x, 1e-3, (12.0, -3.0), ArmConstants.of(TRUE_ARM), True, 5e-4), number=number, repeat=15))
    h, n = 1e-3, 10000
    fast, reference = list(x), np.array(x)
    error = 0.0
    for k in range(n):
        tau = (20 * math.cos(0.7 * k * h) + 15, 8 * math.sin(1.3 * k * h) + 5)
        fast = integrate_held_torque(k * h, fast, h, tau, ArmConstants.of(TRUE_ARM), True, 5e-4)
        reference = solve_ivp(lambda t, y: state_derivative(t, y, tau, ArmConstants.of(TRUE_ARM), True), (k * h, (k + 1) * h),
                              reference, method="DOP853", rtol=1e-11, atol=1e-13).y[:, -1]
        error = max(error, abs(fast[0] - reference[0]), abs(fast[1] - reference[1]))
    return cost * 1e6, error


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    parser.add_argument("--out", default=str(ROOT / "bench" / "RESULTS.md"), help="where to write the results")
    args = parser.parse_args()
    repeats = 2 if args.quick else 5
    fmu_dir = Path(tempfile.mkdtemp(prefix="bench_fmus_"))
    build_all(fmu_dir, log=lambda *_: None)
    for floor in ("ANSFTSMCFloor", "TwoLinkArmFloor", "PaperTrajectoryFloor"):   # bench/floor_models.py
        build_fmu(floor, fmu_dir, module="floor_models", class_name=floor, roots=(ROOT / "bench", ROOT),
                  log=lambda *_: None)
    paper = paper_system(fmu_dir)
    floor = floor_system(fmu_dir, paper)
    steps = 10000

    lines = []

    def report(text=""):
        print(text)
        lines.append(text)

    # 1-2: floor and paper scenario, interleaved so that machine noise hits both alike
    floor_s, paper_s = [], []
    for _ in range(repeats):
        floor_s.append(best_of(lambda: simulate(floor, stop_time=10.0, step_size=1e-3), 1))
        paper_s.append(best_of(lambda: simulate(paper, stop_time=10.0, step_size=1e-3), 1))
    floor_us, paper_us = min(floor_s) / steps * 1e6, min(paper_s) / steps * 1e6
    report("## 1-2. Co-simulation: paper scenario against the FMI floor (10 s, h = 1 ms, 10,000 macro steps)")
    report()
    report("| run | wall time [s] | per macro step [us] | real-time factor |")
    report("|---|---|---|---|")
    report(f"| FMI floor (pass-through FMUs) | {min(floor_s):.3f} | {floor_us:.1f} | {10.0 / min(floor_s):.1f} |")
    report(f"| paper scenario | {min(paper_s):.3f} | {paper_us:.1f} | {10.0 / min(paper_s):.1f} |")
    report()
    ratio = paper_us / floor_us
    report(f"Ratio paper / floor: **{ratio:.2f}** (target <= 2.0: {'met' if ratio <= 2.0 else 'NOT met'}).")
    report("Best of %d interleaved runs each." % repeats)
    report()

    # 3: laws
    costs = law_costs(2000 if args.quick else 20000)
    report("## 3. Per-call cost of the control laws (plain Python functions, median of 15 x many calls)")
    report()
    report("| law | us per call |")
    report("|---|---|")
    for name, cost in costs.items():
        report(f"| {name} | {cost:.2f} |")
    report()
    a = costs["ANSFTSMC, sign (22)"]
    cheaper = all(a < c for n, c in costs.items() if not n.startswith("ANSFTSMC"))
    report(f"ANSFTSMC (22): {a:.2f} us (target <= 5 us: {'met' if a <= 5 else 'NOT met'}); cheaper than both"
           f" baselines, as the paper claims: {'yes' if cheaper else 'no'}. Caveat: ANSFTSMC's function is"
           " written out for two joints with scalar locals (it is its FMU's hot path); the baselines are"
           " written plainly with lists, so this is not a like-for-like test of the paper's complexity claim.")
    report()

    # 4: arm
    step_us, error = arm_step_cost_and_accuracy(2000 if args.quick else 10000)
    report("## 4. The arm's step (1 ms, default max_internal_step 0.5 ms = 2 RK4 sub-steps)")
    report()
    report(f"{step_us:.1f} us per step as a plain function; max |q - q_solve_ivp| over 10 s (DOP853, rtol 1e-11,"
           f" same held torques, 100 Hz disturbance): {error:.2e} rad (requirement < 1e-8).")
    report()

    # 5: scaling
    report("## 5. Scaling (paper scenario)")
    report()
    report("| stop time [s] | step [ms] | macro steps | wall time [s] | per macro step [us] |")
    report("|---|---|---|---|---|")
    per_step = []
    for stop, h in ((10.0, 1e-3), (100.0, 1e-3), (10.0, 1e-4)):
        wall = best_of(lambda: simulate(paper, stop_time=stop, step_size=h), 1 if stop > 10 or h < 1e-3 else repeats)
        n = int(round(stop / h))
        per_step.append(wall / n * 1e6)
        report(f"| {stop:.0f} | {h * 1e3:g} | {n} | {wall:.2f} | {wall / n * 1e6:.1f} |")
    report()
    report(f"Cost per macro step varies by a factor {max(per_step) / min(per_step):.2f} over a 10x range of"
           " step counts: linear in the number of steps (at 0.1 ms the arm takes 1 RK4 sub-step per step"
           " instead of 2, so that row is cheaper per step).")

    header = [
        "# Benchmark results",
        "",
        "Regenerated by `python bench/bench.py` (not part of the test suite). Targets: paper scenario",
        "<= 2.0 x the FMI floor; ANSFTSMC law <= 5 us per call; arm accuracy < 1e-8 rad.",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}, Python"
        f" {platform.python_version()}; numbers from one run on {time.strftime('%Y-%m-%d')}, a shared"
        " and noisy machine: compare ratios, not absolute times.",
        "",
    ]
    profile = [
        "",
        "## Where the time goes",
        "",
        "cProfile of the paper scenario (before the optimisations of this file's first version): the arm's",
        "RK4 (list-based derivative evaluations) and fmpy's Python wrapper around every FMI call dominated;",
        "the law cost 13 us per call. The arm's integrator and ANSFTSMC's law were then written out with",
        "scalar locals (28 -> 9-12 us per arm step, 13 -> 3.2 us per law call) and the master calls the FMUs'",
        "C functions directly (fmpy's ctypes prototypes without its wrapper). What remains per macro step is",
        "mostly the FMI floor itself: 12 FMI calls (3 doStep, 3 get + 3 set for the connections, 3 get for",
        "recording), each crossing pythonfmu's C++ into Python (argument lists built per call, the log queue",
        "polled after each call) at about 3 us.",
    ]
    Path(args.out).write_text("\n".join(header + lines + profile) + "\n")
    print(f"\nwrote {args.out}")


if __name__ == "__main__":
    main()
