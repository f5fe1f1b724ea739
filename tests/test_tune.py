"""``ansftsmc tune``: a seeded differential evolution of a controller's gains on the sweep machinery, the
best gains written as a scenario that ``ansftsmc run`` takes; its cost recomputed here with numpy."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from fmpy.util import read_csv

pytestmark = pytest.mark.slow   # many co-simulations, on a dask cluster

SEARCH = ["--gain", "k1", "--gain", "lambda1", "--generations", "2", "--population", "3", "--stop-time", "3",
          "--settle", "1", "--seed", "4"]
WEIGHT = 1e-6


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "ansftsmc", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=600)


def best_line(done):
    assert done.returncode == 0, done.stderr
    return next(line for line in done.stdout.splitlines() if line.startswith("best J = "))


def recomputed_cost(results_csv, settle=1.0, weight=WEIGHT):
    """J of a run from its results.csv, with numpy: sum_i int_{t >= settle} |q_i - q_ref_i| dt + w sum_i TV(tau_i)."""
    r = read_csv(str(results_csv))
    t = r["time"]
    after = t >= settle - 1e-12
    j = 0.0
    for i in (1, 2):
        e = np.abs(r[f"plant.q[{i}]"] - r[f"reference.q_ref[{i}]"])[after]
        j += float(np.sum(0.5 * (e[1:] + e[:-1]) * np.diff(t[after])))
        j += weight * float(np.abs(np.diff(r[f"controller.tau[{i}]"])).sum())
    return j


def test_tune_improves_on_the_start_writes_a_runnable_scenario_and_is_reproducible(fmu_dir, tmp_path):
    done = cli("tune", *SEARCH, "--workers", "2", "--out", "a", "--build-dir", fmu_dir, cwd=tmp_path)
    line = best_line(done)
    best = float(line.split("best J = ")[1].split()[0])
    start = float(line.split("the scenario's gains: ")[1].split(")")[0].split()[0])
    assert best <= start
    # the scenario it wrote runs, and its cost is the one reported
    done = cli("run", "a/best.toml", "--no-plots", "--out", "run", "--build-dir", fmu_dir, "-q", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    written = float((tmp_path / "a" / "best.toml").read_text().splitlines()[0].split("J = ")[1])   # repr
    assert written == pytest.approx(best, rel=1e-5)
    assert recomputed_cost(tmp_path / "run" / "results.csv") == pytest.approx(written, rel=1e-9)
    # the paper's gains by the same cost: the start
    done = cli("run", "paper", "--stop-time", "3", "--no-plots", "--out", "paper", "--build-dir", fmu_dir, "-q",
               cwd=tmp_path)
    assert recomputed_cost(tmp_path / "paper" / "results.csv") == pytest.approx(start, rel=1e-5)   # printed to 6 digits
    # the same seed gives the same gains, serially in this process as on dask
    again = best_line(cli("tune", *SEARCH, "--workers", "0", "--out", "b", "--build-dir", fmu_dir, cwd=tmp_path))
    assert again.split(" after ")[1] == line.split(" after ")[1]
    # at most (generations + 1) x population x gains candidates, each run once (a repeated one is not rerun)
    journal = (tmp_path / "a" / "evaluations.jsonl").read_text()
    evaluated = len(journal.splitlines()) - 1
    assert 2 * 3 <= evaluated <= 3 * 2 * 3 and f"after {evaluated} runs" in line
    assert len((tmp_path / "a" / "history.csv").read_text().splitlines()) == 1 + evaluated
    assert (tmp_path / "a" / "history.png").is_file()
    # resumed, a finished search runs nothing again
    resumed = cli("tune", *SEARCH, "--workers", "0", "--out", "a", "--resume", "--build-dir", fmu_dir, cwd=tmp_path)
    assert best_line(resumed) == line and f"resuming: {evaluated} candidates already evaluated" in resumed.stdout
    assert (tmp_path / "a" / "evaluations.jsonl").read_text() == journal


def test_a_perturbed_start_finds_gains_at_least_as_good_as_the_papers(fmu_dir, tmp_path):
    from ansftsmc.paper import SCENARIO_DIR
    text = (SCENARIO_DIR / "paper.toml").read_text().replace("[parameters.controller]\n",
                                                            "[parameters.controller]\nk1 = 0.6\nlambda1 = 4.8\n")
    (tmp_path / "perturbed.toml").write_text(text)
    line = best_line(cli("tune", "perturbed.toml", *SEARCH, "--workers", "0", "--out", "t", "--build-dir", fmu_dir,
                         cwd=tmp_path))
    done = cli("run", "paper", "--stop-time", "3", "--no-plots", "--out", "paper", "--build-dir", fmu_dir, "-q",
               cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert float(line.split("best J = ")[1].split()[0]) <= recomputed_cost(tmp_path / "paper" / "results.csv")


@pytest.mark.parametrize("arguments, message", [
    (["--gain", "b0"], "--gain b0: not a parameter of the controller with a declared range"),
    (["--controller", "NSFTSMC", "--gain", "delta"], "--gain delta: the FMU declares no recommended range for it"),
    (["--gain", "k1=0:3"], "--gain k1=0.0:3.0: the range must be LOW < HIGH within (0.0, inf)"),
    (["--gain", "k1=1"], "--gain 'k1=1': expected NAME or NAME=LOW:HIGH"),
    (["--settle", "20"], "--settle 20.0: must lie in [0, 10)"),
])
def test_what_cannot_be_searched_is_said(fmu_dir, tmp_path, arguments, message):
    done = cli("tune", *arguments, "--workers", "0", "--build-dir", fmu_dir, cwd=tmp_path)
    assert done.returncode == 2 and message in done.stderr, done.stderr


def test_the_cost_of_infeasible_and_failed_runs():
    from ansftsmc.tune import FAILED, INFEASIBLE, cost
    row = {"iae_after": 0.5, "tv": 1e3, "max_tau[1]": 10.0, "max_tau[2]": 30.0}
    assert cost(row, 1e-3, [50.0, 50.0], 6.0) == 0.5 + 1.0
    assert cost(row, 1e-3, [50.0, 20.0], 6.0) == INFEASIBLE + 10.0
    assert cost(row, 1e-3, [50.0, 29.5], 6.0) == INFEASIBLE + 0.5     # any excess, however small, is infeasible
    # a failed run costs more than any that ran, and the less the sooner it failed
    assert cost({"error": "diverged", "failed_at": 0.25}, 1e-3, [50.0, 50.0], 6.0) == FAILED + 5.75
    assert cost({"error": "refused", "failed_at": None}, 1e-3, [50.0, 50.0], 6.0) == FAILED + 6.0
    assert cost({"error": "the evaluation failed"}, 1e-3, [50.0, 50.0], 6.0) == FAILED + 6.0
    assert cost({**row, "iae_after": math.nan}, 1e-3, [50.0, 50.0], 6.0) == FAILED + 6.0
    assert FAILED > INFEASIBLE + 1e8 and json.loads(json.dumps(FAILED)) == FAILED


@pytest.mark.parametrize("low, high", [(0.1, 20.0), (0.02, 2.0), (1e-9, 1.0), (-3.0, 7.3),
                                       (4.096103570980731e-11, 17.265083563455317)])   # a million ulps of low
def test_a_start_on_a_bound_is_a_start_scipy_takes(low, high):
    # scipy scales x0 as (x - mid) * (1 / width) + 0.5; a start equal to a bound can round to just below 0
    from scipy.optimize import differential_evolution

    from ansftsmc.tune import gain_space
    variables = {"g": ("(-inf, inf)", "")}
    for start in (low, high, low - 1.0, high + 1.0):
        [(_, _, _, x0)] = gain_space(variables, {"g": start}, {"g": (low, high)})
        moved = abs(x0 - min(max(start, low), high))       # by a few ulps of the midpoint's size at most
        assert low <= x0 <= high and moved <= 4 * np.spacing(max(abs(low), abs(high)))
        differential_evolution(lambda x: 0.0, [(low, high)], x0=[x0], maxiter=1, popsize=2, seed=0)


def test_a_nan_start_is_refused_naming_the_gain():
    # a nan would reach differential_evolution as x0 (clipping keeps nan), which refuses it without a name
    from ansftsmc.tune import TuneError, gain_space
    with pytest.raises(TuneError, match="--gain g: its value in the scenario is nan"):
        gain_space({"g": ("(-inf, inf)", "")}, {"g": math.nan}, {"g": (0.0, 1.0)})


def _scaled(y, low, high):
    # scipy's scaling of a start into [0, 1] (differential_evolution's _scale_parameters' inverse)
    return (y - 0.5 * (low + high)) * (1.0 / abs(high - low)) + 0.5


def _nearest_accepted(c, low, high):
    # the float nearest c (a bound) whose scaling lies in [0, 1], by bisection towards the other bound
    if 0.0 <= _scaled(c, low, high) <= 1.0:
        return c
    bad, good = c, (high if _scaled(c, low, high) < 0.0 else low)
    while (m := bad + (good - bad) / 2) not in (bad, good):
        bad, good = (bad, m) if 0.0 <= _scaled(m, low, high) <= 1.0 else (m, good)
    return good


@pytest.mark.parametrize("low, high", [(0.0, 1.0),                     # the bounds scale to exactly 0 and 1
                                       (-5.0, -4.8),                   # high scales to just above 1
                                       (-2.0392732691684845, -1.0420336288002388)])  # low: two steps of mid's ulp
def test_the_start_moves_only_when_scipys_scaling_refuses_it_and_then_little(low, high):
    from scipy.optimize import differential_evolution

    from ansftsmc.tune import _inside
    mid = 0.5 * (low + high)
    for start in (low, high, low - 1.0, high + 1.0, mid):
        c = min(max(start, low), high)
        x0 = _inside(start, low, high)
        assert low <= x0 <= high and 0.0 <= _scaled(x0, low, high) <= 1.0
        if 0.0 <= _scaled(c, low, high) <= 1.0:
            assert x0 == c                  # a start scipy takes is not moved
        else:                               # moved, by doubling steps: at most twice as far as needed, plus a step
            assert 0.0 < abs(x0 - c) <= 2.0 * abs(_nearest_accepted(c, low, high) - c) + math.ulp(mid)
        differential_evolution(lambda x: 0.0, [(low, high)], x0=[x0], maxiter=1, popsize=2, seed=0)


def test_the_start_is_found_in_the_history_after_scipys_scaling():
    # differential_evolution keeps x0 scaled into [0, 1] and scales it back: 1e-9 comes back as 1e-9 plus
    # rounding of the order of the range's width, which a relative comparison missed (it printed nan)
    from ansftsmc.tune import gain_space, start_cost
    space = gain_space({"r": ("(0.0, inf)", ""), "b": ("[0.0, inf)", "")}, {"r": 1e-9, "b": 2.0},
                       {"r": (1e-9, 1.0), "b": (0.0, 2.0)})
    mid, width = np.array([0.5 * (s[1] + s[2]) for s in space]), np.array([s[2] - s[1] for s in space])
    start = np.array([s[3] for s in space])
    back = mid + ((start - mid) * (1.0 / width) + 0.5 - 0.5) * width       # scipy's round trip
    assert abs(back[0] - start[0]) > 1e-12 * start[0]                     # 2.7e-8 relative
    history = [{"x": list(start + 0.3 * width), "cost": 1.0}, {"x": list(back), "cost": 2.0}]
    assert start_cost(history, space) == 2.0
    assert math.isnan(start_cost(history[:1], space))


def test_the_printed_cost_says_what_a_failed_or_infeasible_run_costs():
    from ansftsmc.tune import FAILED, INFEASIBLE, cost_text
    assert cost_text(0.000745718366706617) == "0.000745718"
    assert cost_text(FAILED + 5.997) == cost_text(FAILED) == "1e+09 (the run failed)"   # FAILED: the class's floor
    assert cost_text(INFEASIBLE) == "1e+06 (infeasible: the torques exceed tau_max by 0 in all)"
    assert cost_text(INFEASIBLE + 128.02) == "1.00013e+06 (infeasible: the torques exceed tau_max by 128 in all)"
    assert cost_text(math.nan) == "not among the candidates run"
    assert float(cost_text(0.25).split()[0]) == 0.25          # the number first, as scripts read it


def test_the_search_space_is_the_recommended_ranges_or_the_given_ones_within_the_valid_range():
    # bugs caught: a gain without a recommended range searched, a given range outside the valid one (or on
    # its open end) taken, an unknown gain or a missing range passed to the search as nonsense
    from ansftsmc.tune import TuneError, gain_space
    variables = {"k1": ("(0.0, inf)", "[0.1, 20.0]"), "eta": ("[0.0, inf)", ""), "a": ("(1.0, 2.0)", "[1.1, 1.9]")}
    values = {"k1": 25.0, "eta": 0.5, "a": 1.5}
    assert gain_space(variables, values, {}) == [("k1", 0.1, 20.0, 20.0), ("a", 1.1, 1.9, 1.5)]
    assert gain_space(variables, values, {"eta": (0.0, 2.0), "k1": None}) == [("eta", 0.0, 2.0, 0.5),
                                                                              ("k1", 0.1, 20.0, 20.0)]
    assert gain_space(variables, values, {"a": (1.25, 1.75)}) == [("a", 1.25, 1.75, 1.5)]
    for bounds in ((0.0, 1.0), (1.0, 1.0), (2.0, 1.0), (-1.0, 1.0)):     # k1's valid range is open at 0
        with pytest.raises(TuneError, match=r"--gain k1=.*: the range must be LOW < HIGH within \(0.0, inf\)"):
            gain_space(variables, values, {"k1": bounds})
    for bounds in ((1.0, 1.5), (1.5, 2.0), (1.5, 2.5), (0.5, 1.5)):     # a's is open at both ends
        with pytest.raises(TuneError, match="the range must be LOW < HIGH within"):
            gain_space(variables, values, {"a": bounds})
    with pytest.raises(TuneError, match="--gain b0: not a parameter of the controller with a declared range;"
                                        " those are k1, eta, a"):
        gain_space(variables, values, {"b0": None})
    with pytest.raises(TuneError, match=r"--gain eta: the FMU declares no recommended range for it; give one:"
                                        r" --gain eta=LOW:HIGH within \[0.0, inf\)"):
        gain_space(variables, values, {"eta": None})
    with pytest.raises(TuneError, match="declares no recommended ranges"):
        gain_space({"eta": ("[0.0, inf)", "")}, values, {})
