"""The 10 s paper loop in our master, in libcosim and in Ecos, on the same FMUs; prints the figures
of one run and writes bench/RESULTS_engines.md.

Run:  python bench/bench_engines.py [--repeats N] [--stop-time T]

Every engine records the same variables (the arm's q and dq, the torques, the reference's q_ref:
8 signals) at every 1 ms step.  Each case runs in a process of its own, ``--repeats`` times
(default 3), and the smallest wall time is reported: loading/instantiating the FMUs, initialising,
stepping and collecting the results (what a user waits for), with the process start and the
imports left out.  Ratios are to our Jacobi master, the algorithm the engines use; the agreement
column is the largest difference of the joint angles from it.

Cases: ours (Gauss-Seidel, the default, and Jacobi); libcosim 0.11.2 (libcosimpy 0.0.6) from the
SSP archive of ``ansftsmc export-ssp`` (numWorkerThreads="0": the calling thread), from an archive
with libcosim's default worker threads, and assembled through its API (worker threads: its API
has no way to choose); Ecos 0.7.2 (ecospy) from the archive and through its API.  The libcosim
worker-thread case again with the process on one CPU (``os.sched_setaffinity``: the engine's
threads inherit it), and Ecos with the shim's gate not spinning.  Then what the engines cost by
themselves: the same loop with no-op C FMUs (``bench/noop_fmu.c`` in copies of the FMUs: same
model descriptions, no Python, nothing computed).  And the FMU containers of the FMU Manipulation
Toolbox 2.0 built from the archive (``fmucontainer -container loop.ssp:0.001``, FMI 2.0 and 3.0
interfaces), run by fmpy's ``simulate_fmu`` (its own per-step loop in Python) and, the FMI 2.0 one, by
our master as a one-component system (our C stepping loop: the container's own cost beside ours),
also with the no-op C FMUs inside.
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

RECORD = ["plant.q[1]", "plant.q[2]", "plant.dq[1]", "plant.dq[2]", "controller.tau[1]", "controller.tau[2]",
          "reference.q_ref[1]", "reference.q_ref[2]"]
ANGLES = ["plant.q[1]", "plant.q[2]"]
STEP = 1e-3
CASES = [
    ("ours, Gauss-Seidel (default)", "ours-gs"),
    ("ours, Jacobi", "ours-jacobi"),
    ("libcosim, SSP, no worker threads", "libcosim-ssp"),
    ("libcosim, SSP, default worker threads", "libcosim-ssp-threads"),
    ("libcosim, SSP, default worker threads, process on one CPU", "libcosim-ssp-threads-pinned"),
    ("libcosim, API (worker threads)", "libcosim-api"),
    ("Ecos, SSP", "ecos-ssp"),
    ("Ecos, SSP, the shim's gate without spinning (ANSFTSMC_SHIM_SPIN_US=0)", "ecos-ssp-nospin"),
    ("Ecos, API", "ecos-api"),
    ("no-op C FMUs: libcosim, SSP, no worker threads", "noop-libcosim-ssp"),
    ("no-op C FMUs: libcosim, SSP, default worker threads", "noop-libcosim-ssp-threads"),
    ("no-op C FMUs: libcosim, SSP, default worker threads, process on one CPU", "noop-libcosim-ssp-threads-pinned"),
    ("no-op C FMUs: Ecos, SSP", "noop-ecos-ssp"),
    ("container FMI 2.0, in fmpy's simulate_fmu", "container-fmi2-fmpy"),
    ("container FMI 3.0, in fmpy's simulate_fmu", "container-fmi3-fmpy"),
    ("container FMI 2.0, in our master", "container-fmi2-ours"),
    ("no-op C FMUs: container FMI 2.0, in fmpy's simulate_fmu", "noop-container-fmi2-fmpy"),
    ("no-op C FMUs: container FMI 2.0, in our master", "noop-container-fmi2-ours"),
    ("no-op C FMUs: fmpy's simulate_fmu around one (the controller's)", "noop-fmpy-alone"),
]


def run_case(case, fmu_dirs, archives, stop_time):
    """One run of ``case``; returns the result (imports done before)."""
    from ansftsmc.paper import load
    from cosim import engines, simulate

    fmus = "noop" if case.startswith("noop-") else "ours"
    case = case.removeprefix("noop-").removesuffix("-pinned").removesuffix("-nospin")
    scenario = load("paper", fmu_dir=fmu_dirs[fmus])
    scenario.system.record = RECORD
    if case == "ours-gs":
        return simulate(scenario.system, stop_time=stop_time, step_size=STEP)
    if case == "ours-jacobi":
        return simulate(scenario.system, stop_time=stop_time, step_size=STEP, master="jacobi")
    if case == "libcosim-ssp":
        return engines.libcosim_ssp(archives[fmus]["calling thread"], stop_time, RECORD, STEP)
    if case == "libcosim-ssp-threads":
        return engines.libcosim_ssp(archives[fmus]["worker threads"], stop_time, RECORD, STEP)
    if case == "libcosim-api":
        return engines.libcosim_system(scenario.system, stop_time, STEP, RECORD)
    if case == "ecos-ssp":
        return engines.ecos_ssp(archives[fmus]["calling thread"], stop_time, STEP, RECORD,
                                parameter_set=scenario.name)
    if case == "ecos-api":
        return engines.ecos_system(scenario.system, stop_time, STEP, RECORD)
    if case.startswith("container-"):
        container = archives[fmus][case.split("-")[1]]
        if case.endswith("-fmpy"):
            from fmpy import simulate_fmu
            return simulate_fmu(container, stop_time=stop_time, step_size=STEP, output_interval=STEP, output=RECORD)
        from cosim import System
        names = [f"loop.{name}" for name in RECORD]
        result = simulate(System(components={"loop": container}, record=names), stop_time=stop_time, step_size=STEP,
                          master="jacobi")
        return result.astype([("time", float)] + [(name, float) for name in RECORD])
    if case == "fmpy-alone":
        from fmpy import simulate_fmu
        return simulate_fmu(str(Path(fmu_dirs[fmus]) / "ANSFTSMC.fmu"), stop_time=stop_time, step_size=STEP,
                            output_interval=STEP, output=["tau[1]", "tau[2]"])
    raise ValueError(case)


def worker(case, config, stop_time, repeats, out):
    import cosim.engines  # noqa: F401  (imports outside the timing)
    if "libcosim" in case:
        import libcosimpy.CosimExecution  # noqa: F401
    if "ecos" in case:
        import ecospy  # noqa: F401
    if case.endswith("-pinned"):   # the engine's threads, made later, inherit the affinity
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = run_case(case, config["fmu_dirs"], config["archives"], stop_time)
        times.append(time.perf_counter() - start)
    np.save(out, result)
    print(json.dumps(times))


def noop_fmus(fmu_dir, target):
    """Copies of the FMUs in ``fmu_dir`` with the binary of ``noop_fmu.c`` instead of theirs (same
    model descriptions; no Python, no resources) in ``target``."""
    import zipfile

    from fmpy import read_model_description

    from bench_threads import compile_c

    target.mkdir(parents=True, exist_ok=True)
    binary = target / "noop_fmu.so"
    compile_c(Path(__file__).parent / "noop_fmu.c", binary, shared=True)
    for fmu in fmu_dir.glob("*.fmu"):
        identifier = read_model_description(str(fmu)).coSimulation.modelIdentifier
        with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(target / fmu.name, "w") as copy:
            for item in source.infolist():
                if not item.filename.startswith(("binaries/", "resources/")):
                    copy.writestr(item, source.read(item))
            copy.write(binary, f"binaries/linux64/{identifier}.so")
    return target


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--stop-time", type=float, default=10.0)
    parser.add_argument("--worker", nargs=4, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        case, config, repeats, out = args.worker
        worker(case, json.loads(config), args.stop_time, int(repeats), out)
        return

    from ansftsmc.build import build_all
    from ansftsmc.paper import load
    from ansftsmc.ssp import export_ssp as export_with_start_values
    from cosim.ssp import export_ssp

    work = Path(tempfile.mkdtemp(prefix="bench_engines_"))
    fmu_dir = work / "fmus"
    build_all(fmu_dir, log=lambda *_: None)
    fmu_dirs = {"ours": fmu_dir, "noop": noop_fmus(fmu_dir, work / "noop")}
    archives = {}
    for fmus, directory in fmu_dirs.items():
        scenario = load("paper", fmu_dir=directory)
        archives[fmus] = {"calling thread": str(export_ssp(scenario, work / f"{fmus}.ssp")),
                          "worker threads": str(export_ssp(scenario, work / f"{fmus}_threads.ssp",
                                                           worker_threads=None))}
        loop = work / fmus / "loop.ssp"
        export_with_start_values(scenario, loop)
        for version in (2, 3):
            subprocess.run([str(Path(sys.executable).parent / "fmucontainer"), "-container", "loop.ssp:0.001",
                            "-fmi", str(version)], cwd=loop.parent, check=True, capture_output=True)
            archives[fmus][f"fmi{version}"] = str(loop.parent / f"loop_fmi{version}.fmu")
            (loop.parent / "loop.fmu").rename(archives[fmus][f"fmi{version}"])
    config = json.dumps({"fmu_dirs": {k: str(v) for k, v in fmu_dirs.items()}, "archives": archives})
    rows, results = [], {}
    for label, case in CASES:
        out = work / f"{case}.npy"
        env = dict(os.environ, ANSFTSMC_SHIM_SPIN_US="0") if case.endswith("-nospin") else None
        done = subprocess.run([sys.executable, __file__, "--stop-time", str(args.stop_time), "--worker", case,
                               config, str(args.repeats), str(out)], capture_output=True, text=True, env=env)
        if done.returncode != 0:
            print(f"{label}: failed\n{done.stderr[-2000:]}", file=sys.stderr)
            rows.append((label, None))
            continue
        times = json.loads(done.stdout.strip().splitlines()[-1])
        results[case] = np.load(out)
        rows.append((label, case, min(times)))
    reference = results["ours-jacobi"]
    n_steps = round(args.stop_time / STEP)
    base = dict((case, t) for _, case, t in [r for r in rows if len(r) == 3])["ours-jacobi"]
    lines = [f"# Engines: the {args.stop_time:g} s paper loop (1 ms, {len(RECORD)} recorded signals)", "",
             f"One run of `python bench/bench_engines.py` ({platform.python_version()}, {platform.machine()},"
             f" best of {args.repeats} per case, each case in its own process).", "",
             "| case | wall [s] | us per step | real-time factor | ratio to ours (Jacobi) | largest difference of q from ours (Jacobi) [rad] |",
             "|---|---|---|---|---|---|"]
    for row in rows:
        if len(row) == 2:
            lines.append(f"| {row[0]} | failed | | | | |")
            continue
        label, case, wall = row
        result = results[case]
        agreement = ("(no model)" if case.startswith("noop-") else
                     f"{max(np.abs(result[name] - reference[name]).max() for name in ANGLES):.1e}")
        if case.startswith("noop-") or case == "fmpy-alone":
            agreement = "(no model)"
        lines.append(f"| {label} | {wall:.3f} | {wall / n_steps * 1e6:.0f} | {args.stop_time / wall:.1f} |"
                     f" {wall / base:.2f} | {agreement} |")
    walls = {case: t for _, case, t in [r for r in rows if len(r) == 3]}
    if all(case in walls for case in ("libcosim-ssp", "libcosim-ssp-threads", "noop-libcosim-ssp",
                                      "noop-libcosim-ssp-threads")):
        def per_step(case):
            return walls[case] / n_steps * 1e6
        ours = per_step("libcosim-ssp-threads") - per_step("libcosim-ssp")
        engine = per_step("noop-libcosim-ssp-threads") - per_step("noop-libcosim-ssp")
        lines += ["", f"libcosim's worker threads ({os.cpu_count()} CPUs: libcosim makes CPUs - 1 of them, so one"
                      f" here, and no other thread takes the GIL) add {ours:.0f} us per step to the paper loop and"
                      f" {engine:.0f} us per step to C FMUs that do nothing (same model descriptions, no Python): that"
                      " much is the engine's own thread pool with any FMU, a condition-variable wake-up of the other"
                      " thread per task and per step, each across CPUs.  The rest grows with the FMUs' work (a"
                      " thread that slept between tasks finds its caches cold; not measured apart).  Worker threads against the"
                      f" calling thread: {walls['libcosim-ssp-threads'] / walls['libcosim-ssp']:.2f}x for the paper"
                      f" loop, {walls['noop-libcosim-ssp-threads'] / walls['noop-libcosim-ssp']:.1f}x for the no-op FMUs."]
        if "libcosim-ssp-threads-pinned" in walls:
            lines[-1] += (f"  With the process on one CPU: {walls['libcosim-ssp-threads-pinned'] / walls['libcosim-ssp']:.2f}x"
                          " (the wake-ups stay on one CPU).")
    if all(case in walls for case in ("ecos-ssp", "ecos-ssp-nospin", "noop-ecos-ssp")):
        lines += ["", "Ecos steps the FMUs on two threads at once, which take turns at the GIL: with no-op C FMUs"
                      f" it costs {walls['noop-ecos-ssp'] / n_steps * 1e6:.0f} us per step; the shim's gate (one thread"
                      " at a time into Python, the others spinning for up to 50 us before they sleep) takes the"
                      f" paper loop from {walls['ecos-ssp-nospin']:.2f} s (waiters sleep) to {walls['ecos-ssp']:.2f} s."]
    if all(case in walls for case in ("container-fmi2-ours", "noop-container-fmi2-ours", "container-fmi2-fmpy",
                                      "noop-container-fmi2-fmpy", "noop-fmpy-alone")):
        def per_step(case):
            return walls[case] / n_steps * 1e6
        lines += ["", f"The container: {walls['container-fmi2-ours'] / base:.2f}x our Jacobi master when our master"
                      f" runs it, {walls['container-fmi2-fmpy'] / base:.2f}x in fmpy's simulate_fmu. With no-op C"
                      f" FMUs inside it costs {per_step('noop-container-fmi2-ours'):.1f} us per step in our master"
                      f" and {per_step('noop-container-fmi2-fmpy'):.1f} us in fmpy, whose loop around one no-op FMU"
                      f" alone costs {per_step('noop-fmpy-alone'):.1f} us per step: fmpy's Python loop, not the"
                      " container, is what simulate_fmu adds. Per step, the container with our FMUs costs"
                      f" {per_step('container-fmi2-ours') - per_step('ours-jacobi'):+.1f} us against our master"
                      " stepping the same FMUs."]
    gauss_seidel = results.get("ours-gs")
    if gauss_seidel is not None:
        difference = max(np.abs(gauss_seidel[name] - reference[name]).max() for name in ANGLES)
        where = int(np.argmax(np.abs(gauss_seidel["plant.q[2]"] - reference["plant.q[2]"])))
        lines += ["", f"Gauss-Seidel against Jacobi (one step of delay in the loop): the joint angles differ by up to"
                      f" {difference:.2e} rad (largest on q[2] at t = {reference['time'][where]:.3f} s); the engines"
                      " are Jacobi masters."]
    text = "\n".join(lines) + "\n"
    print(text)
    (ROOT / "bench" / "RESULTS_engines.md").write_text(text)


if __name__ == "__main__":
    main()
