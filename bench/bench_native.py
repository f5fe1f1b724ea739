"""Native C FMUs against the Python ones, from one run: the paper loop through the project's master and in a
C host (us per 1 ms step), the first fmi2Instantiate, the FMU sizes, where `ansftsmc run paper --native`
spends its time (results.csv before and after its block writer), and a tiny `ansftsmc tune`.  Writes
bench/RESULTS_native.md (and prints it).  Not part of the test suite: timings on a shared machine.

    python bench/bench_native.py [--repeats 5] [--out bench/RESULTS_native.md]
"""
import argparse
import datetime
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from ansftsmc import cli  # noqa: E402
from ansftsmc.build import build_all  # noqa: E402
from ansftsmc.paper import paper_system  # noqa: E402
from bench_runtime import INSTANTIATE_SOURCE  # noqa: E402
from bench_threads import LOOP_MODELS, LOOP_SOURCE, compile_c, unpack  # noqa: E402
from cosim import Simulation, simulate  # noqa: E402
import cosim.results as results_module  # noqa: E402
from cosim.results import write_csv  # noqa: E402

STOP, H = 10.0, 1e-3
STEPS = round(STOP / H)
#: what `ansftsmc run` imports before its first phase (the figures' matplotlib is in their phase)
IMPORTS = ("import ansftsmc.cli, ansftsmc.build, ansftsmc.paper, ansftsmc.metrics, cosim.master, cosim.results,"
           " fmu_build.native.build")
FORMS = ("native", "Python, self-contained", "Python, lean")


def best(function, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def interleaved(functions, repeats):
    """{name: best time} of ``functions`` {name: f}, run in turns (a load spike hits all alike)."""
    times = {name: [] for name in functions}
    for _ in range(repeats):
        for name, function in functions.items():
            start = time.perf_counter()
            function()
            times[name].append(time.perf_counter() - start)
    return {name: min(t) for name, t in times.items()}


def savetxt_csv(path, result):
    """results.csv as it was written before: np.savetxt, row by row (the reference text)."""
    names = result.dtype.names
    np.savetxt(path, np.column_stack([result[n] for n in names]), delimiter=",",
               header=",".join(f'"{n}"' for n in names), comments="", fmt="%.17g")


def run_c(command):
    done = subprocess.run([str(c) for c in command], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def ansftsmc(*args, cwd):
    done = subprocess.run([sys.executable, "-m", "ansftsmc", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=1200, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs of each timing, best kept (default 5)")
    parser.add_argument("--out", default=str(HERE / "RESULTS_native.md"), help="the results file to write")
    options = parser.parse_args()
    repeats = options.repeats
    load_before = os.getloadavg()
    lines = []
    with tempfile.TemporaryDirectory(prefix="bench_native_") as temp:
        temp = Path(temp)
        os.chdir(temp)      # the native FMUs' sources name the model files relative to the folder they are built from
        dirs = {"native": temp / "native", "Python, self-contained": temp / "python", "Python, lean": temp / "lean"}
        not_native = {}
        native_models = list(build_all(dirs["native"], force=True, log=lambda *_: None, native=True,
                                       on_error=lambda name, error: not_native.__setitem__(name, error)))
        build_all(dirs["Python, self-contained"], models=native_models, force=True, log=lambda *_: None)
        build_all(dirs["Python, lean"], models=native_models, force=True, log=lambda *_: None, self_contained=False)

        # (a) the master: Simulation.run (instances made once, reset each run), and simulate() with the loading
        simulations = {form: Simulation(paper_system(d)) for form, d in dirs.items()}
        results = {form: simulations[form].run(stop_time=STOP, step_size=H) for form in FORMS}
        for form in FORMS[1:]:
            assert all(np.array_equal(results[form][n], results["native"][n]) for n in results["native"].dtype.names)
        master = interleaved({form: (lambda s=s: s.run(stop_time=STOP, step_size=H)) for form, s in simulations.items()},
                             repeats)
        for s in simulations.values():
            s.close()
        whole = interleaved({form: (lambda d=d: simulate(paper_system(d), stop_time=STOP, step_size=H))
                             for form, d in dirs.items()}, max(1, repeats // 2))

        # (b) the C host: (T(STEPS) - T(0)) / STEPS, so the step alone; (c) first fmi2Instantiate, sizes
        loop, first = temp / "paper_loop", temp / "first_instantiate"
        compile_c(LOOP_SOURCE, loop)
        (temp / "first.c").write_text(INSTANTIATE_SOURCE)
        compile_c(temp / "first.c", first)
        unpacked = {form: unpack(d, temp / f"unzipped_{k}") for k, (form, d) in enumerate(dirs.items())}
        c_full = {form: [] for form in FORMS}
        c_empty = {form: [] for form in FORMS}
        firsts = {form: [] for form in FORMS}
        ends = set()
        for _ in range(repeats):
            for form, args in unpacked.items():
                seconds, q1, q2 = run_c([loop, "main", *args, STEPS]).split()
                c_full[form].append(float(seconds))
                ends.add((q1, q2))
                c_empty[form].append(float(run_c([loop, "main", *args, 0]).split()[0]))
                firsts[form].append(float(run_c([first, args[0], "ANSFTSMC", args[1]])))
        assert len(ends) == 1, ends      # the same final state from every form, in C as well
        sizes = {form: {m: (d / f"{m}.fmu").stat().st_size for m in native_models} for form, d in dirs.items()}

        # (d) `ansftsmc run paper --native` in its phases, as command_run does them
        out = temp / "out"
        args = cli.make_parser().parse_args(["run", "paper", "--native", "--build-dir", str(dirs["native"]),
                                             "--out", str(out)])
        cli._native_options(args)
        out.mkdir()
        phases = {}

        def phase(name, function):
            phases[name] = best(function, repeats)
            return function()
        phase("build check (up to date: the digest of their inputs)", lambda: cli._build_for(args, lambda *_: None))
        scenario = phase("scenario (read, model descriptions)", lambda: cli._scenario(args, {}))
        phases["load the FMUs (instantiate)"] = best(lambda: Simulation(scenario.system).close(), repeats)
        with Simulation(scenario.system) as simulation:
            result = phase(f"simulate ({STEPS} steps)", lambda: simulation.run(stop_time=scenario.stop_time,
                                                                              step_size=scenario.step_size))
        def python_csv():     # write_csv without its C (as on a machine without a compiler)
            os.environ["COSIM_PYTHON_CSV"] = "1"
            results_module._loaded.clear()
            try:
                write_csv(out / "python.csv", result)
            finally:
                os.environ.pop("COSIM_PYTHON_CSV")
                results_module._loaded.clear()
        writes = interleaved({"np.savetxt, row by row (before)": lambda: savetxt_csv(out / "before.csv", result),
                              "write_csv, Python blocks (no C compiler)": python_csv,
                              "write_csv, C blocks (after)": lambda: write_csv(out / "results.csv", result)}, repeats)
        assert (out / "before.csv").read_text() == (out / "results.csv").read_text() == (out / "python.csv").read_text()
        phases["results.csv (write_csv)"] = writes["write_csv, C blocks (after)"]
        from ansftsmc.figures import paper_figures
        from ansftsmc.metrics import loop_metrics
        phase("metrics", lambda: loop_metrics(result))
        phase("figures (6 PNGs)", lambda: paper_figures(result, out))
        columns = len(result.dtype.names)
        os.makedirs(temp / "build", exist_ok=True)
        os.symlink(dirs["native"], temp / "build" / "native")     # the command's default folder: these FMUs
        imports = best(lambda: subprocess.run([sys.executable, "-c", IMPORTS], check=True, cwd=temp,
                                              env={**os.environ, "PYTHONPATH": str(ROOT)}), max(1, repeats // 2))
        end_to_end = {flags: best(lambda f=flags: ansftsmc("run", "paper", "--native", "--out", "e2e", "-q",
                                                           *f.split(), cwd=temp), max(1, repeats // 2))
                      for flags in ("", "--no-plots")}

        # (e) a tiny tune, Python (self-contained, the default build) against native
        tune = ["tune", "paper", "--gain", "k1", "--gain", "lambda1", "--generations", "2", "--population", "3",
                "--stop-time", "2", "--settle", "0.5", "--workers", "0", "-q"]
        tunes = interleaved({"native": lambda: ansftsmc(*tune, "--native", "--out", "tn", cwd=temp),
                             "Python, self-contained": lambda: ansftsmc(*tune, "--build-dir", str(dirs[FORMS[1]]),
                                                                        "--out", "tp", cwd=temp)}, 1)
        same_tune = (temp / "tn" / "history.csv").read_text() == (temp / "tp" / "history.csv").read_text()
        tune_runs = len((temp / "tn" / "history.csv").read_text().splitlines()) - 1

    load_after = os.getloadavg()
    us = lambda seconds, n=STEPS: f"{seconds / n * 1e6:.1f}"   # noqa: E731
    ratio = lambda a, b: f"{a / b:.1f}x"                       # noqa: E731
    add = lines.append
    add("# Native C FMUs against the Python FMUs")
    add("")
    add(f"Regenerated by `python bench/bench_native.py` (not part of the test suite), {datetime.date.today()}."
        f" Machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}, Python"
        f" {platform.python_version()}; load average {load_before[0]:.2f} before, {load_after[0]:.2f} after (a"
        " shared machine: compare ratios, not absolute times). Best of"
        f" {repeats} interleaved runs unless said. The paper loop: PaperTrajectory -> ANSFTSMC -> TwoLinkArm,"
        f" {STOP:g} s at h = {H * 1e3:g} ms ({STEPS} steps); every form's results equal bit for bit (checked here"
        " too).")
    if not_native:
        add("")
        add(f"Not built natively yet (so not here): {', '.join(not_native)}.")
    add("")
    add("## The paper loop, us per 1 ms step")
    add("")
    add("| FMUs | master: Simulation.run | master: simulate() with loading | C host (bench/paper_loop.c) |")
    add("|---|---|---|---|")
    c_step = {form: (min(c_full[form]) - min(c_empty[form])) for form in FORMS}
    for form in FORMS:
        add(f"| {form} | {us(master[form])} | {us(whole[form])} | {us(c_step[form])} |")
    add(f"| Python self-contained / native | {ratio(master[FORMS[1]], master['native'])} |"
        f" {ratio(whole[FORMS[1]], whole['native'])} | {ratio(c_step[FORMS[1]], c_step['native'])} |")
    add("")
    add("The C host's step: (the loop of 10,000 steps - the loop of none) / 10,000, so instantiation is left out;"
        " the master's Simulation.run includes its reset and initialisation.")
    add("")
    add("## First fmi2Instantiate in a C host (dlopen to return), ms; FMU sizes, KB")
    add("")
    add("| FMUs | first fmi2Instantiate [ms] | " + " | ".join(f"{m} [KB]" for m in native_models) + " |")
    add("|---|---|" + "---|" * len(native_models))
    for form in FORMS:
        add(f"| {form} | {min(firsts[form]) * 1e3:.1f} | "
            + " | ".join(f"{sizes[form][m] / 1e3:.0f}" for m in native_models) + " |")
    add("")
    add("## `ansftsmc run paper --native`: where the time goes, ms")
    add("")
    add("| phase | ms |")
    add("|---|---|")
    for name, seconds in phases.items():
        add(f"| {name} | {seconds * 1e3:.1f} |")
    add(f"| a new Python and the command's imports | {imports * 1e3:.0f} |")
    add(f"| the whole command (a new Python, imports included), with figures | {end_to_end[''] * 1e3:.0f} |")
    add(f"| the whole command, --no-plots | {end_to_end['--no-plots'] * 1e3:.0f} |")
    add("")
    add(f"results.csv ({len(result)} rows of {columns} columns, the same text both ways, checked):")
    add("")
    add("| writer | ms | us per row | per row / native step in the master |")
    add("|---|---|---|---|")
    for name, seconds in writes.items():
        add(f"| {name} | {seconds * 1e3:.1f} | {us(seconds, len(result))} |"
            f" {ratio(seconds / len(result), master['native'] / STEPS)} |")
    add("")
    add("Formatting 17 significant digits was the writer's time (Python's float formatting, or snprintf's, is"
        " several times the native step per row): cosim/csv_rows.c rounds them exactly in integer arithmetic,"
        " a block of rows per call; without a C compiler Python's % formats the same text a block at a time.")
    add("")
    add("## A tiny `ansftsmc tune paper` (2 gains, 2 generations of 6, 2 s runs, --workers 0), s, one run each")
    add("")
    add("| FMUs | s |")
    add("|---|---|")
    for form, seconds in tunes.items():
        add(f"| {form} | {seconds:.1f} |")
    add("")
    add(f"{tune_runs} runs each; the same history.csv both ways: {'yes' if same_tune else 'NO'}."
        " The UR5's: bench/RESULTS_native_robots.md.")
    text = "\n".join(lines) + "\n"
    Path(options.out).write_text(text)
    print(text)


if __name__ == "__main__":
    main()
