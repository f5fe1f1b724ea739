"""The ansftsmc command line and the examples, run as a user would (subprocesses)."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fmpy.util import read_csv

ROOT = Path(__file__).resolve().parent.parent


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "ansftsmc", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


def test_run_writes_results_and_figures(fmu_dir, tmp_path):
    done = cli("run", "paper", "--stop-time", "1", "--build-dir", str(fmu_dir), "--out", "o", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    result = read_csv(tmp_path / "o" / "results.csv")
    assert result.dtype.names[0] == "time" and "controller.b_hat[3]" in result.dtype.names
    assert len(result) == 1001 and result["time"][-1] == 1.0
    figures = sorted(p.name for p in (tmp_path / "o").glob("*.png"))
    assert figures == ["fig3_joint1_tracking.png", "fig4_joint2_tracking.png", "fig5_position_errors.png",
                       "fig6_velocity_errors.png", "fig7_torques.png", "fig8_b_hat.png"]
    assert "max|e|(t>=0.5)" in done.stdout            # the second half of the run


def test_run_with_settings_matches_the_api(fmu_dir, tmp_path):
    from ansftsmc.paper import paper_system
    from cosim import simulate
    done = cli("run", "--set", "controller.switching=tanh", "--set", "plant.m2=1.8", "--stop-time", "0.5",
               "--no-plots", "--build-dir", str(fmu_dir), "--out", "o", "-q", cwd=tmp_path)
    assert done.returncode == 0 and done.stdout.splitlines()[0].split()[:2] == ["joint", "max|e|(t>=0.25)"], done.stderr
    assert "wrote" not in done.stdout and done.stderr == ""        # -q: the metrics only
    expected = simulate(paper_system(fmu_dir, parameters={"controller": {"switching": "tanh"}, "plant": {"m2": 1.8}}),
                        stop_time=0.5)
    got = read_csv(tmp_path / "o" / "results.csv")
    np.testing.assert_array_equal(got["plant.q[2]"], expected["plant.q[2]"])


def test_bad_parameter_is_a_one_line_error(fmu_dir, tmp_path):
    done = cli("run", "--set", "controller.a=0.9", "--no-plots", "--build-dir", str(fmu_dir), cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "controller.a = 0.9 (set by --set controller.a=0.9) is out of range; it must lie in (1.0, inf)" in done.stderr


def test_unknown_variable_is_reported_before_running(fmu_dir, tmp_path):
    done = cli("run", "--set", "controller.k9=1", "--no-plots", "--build-dir", str(fmu_dir), cwd=tmp_path)
    assert done.returncode == 2
    assert "component 'controller'" in done.stderr and "has no variable 'k9'" in done.stderr


def test_validate_command(fmu_dir, tmp_path):
    done = cli("validate", "--build-dir", str(fmu_dir), cwd=tmp_path)
    assert done.returncode == 0, done.stdout
    from ansftsmc.models import MODELS
    assert done.stdout.count(": OK") == len(MODELS)
    broken = tmp_path / "broken.fmu"
    broken.write_bytes(b"not a zip")
    done = cli("validate", str(broken), cwd=tmp_path)
    assert done.returncode == 1 and "problem" in done.stdout


def test_info_lists_variables_with_units(fmu_dir, tmp_path):
    done = cli("info", str(fmu_dir / "ANSFTSMC.fmu"), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith("ANSFTSMC (FMI 2.0, guid {")
    tau = next(line for line in lines if line.startswith("tau[1] "))
    assert tau.split()[1:3] == ["output", "Real"] and "N.m" in tau
    k1 = next(line for line in lines if line.startswith("k1 "))
    assert k1.split()[1:7] == ["parameter", "Real", "2.5", "1/s", "(0.0,", "inf)"]    # valid range: open at 0
    assert "[0.5, 5.0]" in k1                                                         # recommended range
    switching = next(line for line in lines if line.startswith("switching "))
    assert "sign|tanh" in switching
    assert cli("info", "missing.fmu", cwd=tmp_path).returncode == 2


@pytest.mark.slow   # the comparison's ten figures (~4 s)
def test_compare_command_writes_metrics_and_figures(fmu_dir, tmp_path):
    done = cli("compare", "--stop-time", "0.05", "--build-dir", str(fmu_dir), "--out", "o", "-q", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "o" / "metrics.md").is_file() and (tmp_path / "o" / "metrics.csv").is_file()
    assert list((tmp_path / "o").glob("*.png"))


@pytest.mark.slow   # builds three lean FMUs (~3 s)
def test_run_falls_back_to_lean_fmus_where_a_runtime_cannot_be_made(tmp_path, monkeypatch):
    # a machine whose Python has no shared libpython (Debian's without -dev): `run` still runs the
    # paper (in this Python), with a note; `build` without --lean says what is missing
    from ansftsmc import cli
    from fmu_build.python import runtime
    monkeypatch.setattr(runtime, "available", lambda: "the build's Python has no shared libpython (test)")
    lines = []
    args = cli.make_parser().parse_args(["run", "--build-dir", str(tmp_path / "fmus"), "--no-plots", "-q"])
    cli._build_for(args, lines.append)
    assert any("building lean FMUs (the build's Python has no shared libpython (test))" in line for line in lines)
    from fmpy import read_model_description
    assert read_model_description(str(tmp_path / "fmus" / "ANSFTSMC.fmu")).coSimulation.needsExecutionTool
    assert cli.main(["build", "--build-dir", str(tmp_path / "other"), "-q"]) == 2


# ---- a user's mistakes, answered in their terms ---------------------------------------------------

def scenario_file(tmp_path, extra="", name="mine"):
    from ansftsmc.paper import SCENARIO_DIR
    text = (SCENARIO_DIR / "paper.toml").read_text().replace('name = "paper"', f'name = "{name}"')
    (tmp_path / "mine.toml").write_text(text + extra)
    return tmp_path / "mine.toml"


def test_a_typo_gets_did_you_mean(fmu_dir, tmp_path):
    done = cli("run", "--set", "controller.lamda1=5", "--no-plots", "--build-dir", str(fmu_dir), cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip().endswith("has no variable 'lamda1'; did you mean lambda1, lambda2?")


def test_a_value_out_of_range_names_the_parameter_where_it_was_set_and_the_range(fmu_dir, tmp_path):
    done = cli("run", "--set", "controller.k1=-3", "--no-plots", "--build-dir", str(fmu_dir), cwd=tmp_path)
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert done.stderr == ("ansftsmc run: error: controller.k1 = -3.0 (set by --set controller.k1=-3) is out of"
                           " range; it must lie in (0.0, inf) [fmi2ExitInitializationMode failed with status 3"
                           " (error)]\n")
    path = scenario_file(tmp_path)
    text = path.read_text().replace("[parameters.controller]\n", "[parameters.controller]\nk1 = 0.0\n")
    path.write_text(text)
    line = text.splitlines().index("k1 = 0.0") + 1
    done = cli("run", str(path), "--no-plots", "--build-dir", str(fmu_dir), cwd=tmp_path)
    assert done.returncode == 2
    assert f"controller.k1 = 0.0 (set in {path}, line {line}) is out of range; it must lie in (0.0, inf)" in done.stderr


def test_controller_names_in_any_case(fmu_dir, tmp_path):
    done = cli("run", "--controller", "nsftsmc", "--stop-time", "0.05", "--no-plots", "--build-dir", str(fmu_dir),
               "--out", "o", "-q", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "controller.b_hat[1]" not in read_csv(tmp_path / "o" / "results.csv").dtype.names   # not ANSFTSMC
    done = cli("run", "--controller", "pid", "--no-plots", "--build-dir", str(fmu_dir), cwd=tmp_path)
    assert done.returncode == 2 and "unknown controller 'pid'; the controllers are ANSFTSMC, NSTSMC" in done.stderr


def test_fmu_warnings_are_shown_once_and_logged(fmu_dir, tmp_path):
    done = cli("run", "--set", "controller.lambda1=50", "--stop-time", "0.05", "--no-plots", "--build-dir",
               str(fmu_dir), "--out", "o", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    line = ("warning: controller: parameter lambda1 = 50.0 is outside the recommended range [0.5, 5.0];"
            " running anyway (set by --set controller.lambda1=50)")
    assert done.stderr.splitlines() == [line]
    assert (tmp_path / "o" / "run.log").read_text().splitlines() == [line]


def test_inputs_connected_to_nothing_are_named_unless_meant(fmu_dir, tmp_path):
    path = scenario_file(tmp_path)
    text = path.read_text()
    path.write_text(text.replace('    ["plant.q[2]", "controller.q[2]"],\n', ""))
    done = cli("run", str(path), "--stop-time", "0.05", "--no-plots", "--build-dir", str(fmu_dir), "-q", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stderr.startswith(f"warning: {path}: 1 input(s) connected to nothing stay at their start values:"
                                  " controller.q[2]; connect them, or list them under unconnected")
    path.write_text(text)
    done = cli("run", str(path), "--stop-time", "0.05", "--no-plots", "--build-dir", str(fmu_dir), "-q", cwd=tmp_path)
    assert done.returncode == 0 and done.stderr == "", done.stderr          # tau_ext: meant (unconnected = [...])
    path.write_text(text.replace('unconnected = ["plant.tau_ext"]', 'unconnected = ["plant.tau_x"]'))
    done = cli("run", str(path), "--no-plots", "--build-dir", str(fmu_dir), cwd=tmp_path)
    assert done.returncode == 2 and "unconnected: 'plant.tau_x' is not an input" in done.stderr


def test_the_steady_state_error_of_a_short_run_is_its_second_half_and_names_become_folder_names(fmu_dir, tmp_path):
    from ansftsmc.metrics import joint_errors, max_abs
    path = scenario_file(tmp_path, name="heavy arm")
    done = cli("run", str(path), "--stop-time", "0.5", "--no-plots", "--build-dir", str(fmu_dir), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    header = next(line for line in done.stdout.splitlines() if line.lstrip().startswith("joint"))
    assert header.split()[:2] == ["joint", "max|e|(t>=0.25)"], done.stdout
    result = read_csv(tmp_path / "out" / "heavy_arm" / "results.csv")
    rows = [line.split() for line in done.stdout.splitlines() if line.split()[:1] in (["1"], ["2"])]
    assert [float(row[1]) for row in rows] == [float(f"{max_abs(result['time'], joint_errors(result, i), 0.25):.3e}")
                                               for i in (1, 2)]
    assert "n/a" not in done.stdout


def test_a_scenario_builds_only_the_fmus_it_names(tmp_path):
    (tmp_path / "arm.toml").write_text('name = "open arm"\nstop_time = 0.1\nunconnected = ["arm.tau", "arm.tau_ext"]\n'
                                       '[components]\narm = "TwoLinkArm.fmu"\n')
    done = cli("run", "arm.toml", "--no-plots", "--build-dir", "b", "--lean", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in (tmp_path / "b").glob("*.fmu")) == ["TwoLinkArm.fmu"]


# ---- a newcomer's mistakes, each one line (exit 2, no traceback, nothing lost) -----------------------

def one_line_error(done):
    """The line of a one-line error (exit status 2, no traceback)."""
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    return done.stderr.rstrip("\n")


def test_an_output_under_a_file_is_one_line_naming_the_option(tmp_path):
    (tmp_path / "FILE").write_text("")
    for args, option in ((("run", "paper", "--out", "FILE/out"), "--out FILE/out"),
                         (("sweep", "--vary", "plant.m2=uniform(1,2)", "--out", "FILE/out"), "--out FILE/out"),
                         (("export-ssp", "-o", "FILE/loop.ssp"), "-o FILE/loop.ssp"),
                         (("build", "--build-dir", "FILE/fmus"), "--build-dir FILE/fmus"),
                         (("run", "paper", "--build-dir", "FILE/fmus"), "--build-dir FILE/fmus")):
        line = one_line_error(cli(*args, cwd=tmp_path))
        assert line.endswith(f"error: {option}: FILE is a file, not a folder"), line
    assert (tmp_path / "FILE").read_text() == ""


def test_a_bad_run_setting_is_blamed_on_its_option(tmp_path):
    # checked before anything is built: no FMU needed
    line = one_line_error(cli("run", "paper", "--stop-time", "-1", "--build-dir", "b", cwd=tmp_path))
    assert line == "ansftsmc run: error: --stop-time -1: must be > start_time = 0.0"
    assert not list(tmp_path.glob("b/*.fmu"))
    line = one_line_error(cli("sweep", "--step-size", "0", "--vary", "plant.m2=uniform(1,2)", "--build-dir", "b",
                              cwd=tmp_path))
    assert line == "ansftsmc sweep: error: --step-size 0: must be > 0"
    assert not list(tmp_path.glob("b/*.fmu"))


def test_a_command_parses_its_scenario_once(fmu_dir, tmp_path, monkeypatch):
    from ansftsmc import cli as command_line
    from ansftsmc.paper import SCENARIO_DIR
    from cosim.scenario import tomllib
    text, parsed, loads = (SCENARIO_DIR / "paper.toml").read_text(), [], tomllib.loads
    monkeypatch.setattr(tomllib, "loads", lambda s, **kw: (parsed.append(s == text), loads(s, **kw))[1])
    monkeypatch.chdir(tmp_path)
    common = ["--stop-time", "0.01", "--build-dir", str(fmu_dir), "-q"]
    for argv in (["run", "paper", "--no-plots", "--out", "r", *common],
                 ["compare", "--no-plots", "--out", "c", *common],
                 ["sweep", "--vary", "plant.m2=uniform(1,2)", "--samples", "1", "--workers", "0", "--out", "s",
                  *common]):
        parsed.clear()
        assert command_line.main(argv) == 0
        assert parsed.count(True) == 1, (argv[0], parsed)


def test_an_ssp_given_for_an_fmu_says_what_it_is_and_what_to_run(fmu_dir, tmp_path):
    done = cli("export-ssp", "-o", "loop.ssp", "--build-dir", str(fmu_dir), "-q", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    for command in ("info", "validate"):
        line = one_line_error(cli(command, "loop.ssp", cwd=tmp_path))
        assert line.startswith(f"ansftsmc {command}: error: loop.ssp is an SSP archive (a whole loop, as export-ssp"
                               " writes), not an FMU: give one of its FMUs"), line
        assert "ansftsmc run SCENARIO.toml" in line and "KeyError" not in line
    (tmp_path / "x.fmu").write_text("not a zip")
    assert one_line_error(cli("info", "x.fmu", cwd=tmp_path)).endswith("x.fmu: cannot be read as an FMU:"
                                                                       " File is not a zip file")


@pytest.mark.slow   # a sweep on local dask workers, stopped part way (~4 s)
def test_ctrl_c_in_a_terminal_stops_a_sweep_in_one_line(fmu_dir, tmp_path):
    # a terminal sends SIGINT to its whole foreground process group: the dask workers as well
    import os
    import signal
    import time
    process = subprocess.Popen([sys.executable, "-m", "ansftsmc", "sweep", "--vary", "plant.m2=uniform(1.2,1.8)",
                                "--samples", "400", "--stop-time", "1", "--build-dir", str(fmu_dir), "--out", "s", "-q"],
                               cwd=tmp_path, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    journal = tmp_path / "s" / "journal.jsonl"
    try:
        deadline = time.monotonic() + 120
        while not (journal.is_file() and journal.read_text().count("\n") >= 3) and time.monotonic() < deadline:
            time.sleep(0.2)
        os.killpg(process.pid, signal.SIGINT)
        _, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 130, stderr
    assert stderr.count("\n") == 1 and "Traceback" not in stderr, stderr
    assert stderr.startswith("ansftsmc sweep: stopped by SIGINT: ") and "--resume" in stderr


@pytest.mark.slow   # a sweep on a local dask cluster (~3 s)
def test_quiet_means_quiet_with_port_8787_taken(fmu_dir, tmp_path):
    import socket
    taken = socket.socket()
    try:
        taken.bind(("0.0.0.0", 8787))
        taken.listen()
    except OSError:      # taken already, by another process: as good
        pass
    try:
        done = cli("sweep", "--vary", "plant.m2=uniform(1.2,1.8)", "--samples", "2", "--workers", "1", "--stop-time",
                   "0.01", "--build-dir", str(fmu_dir), "--out", "s", "-q", cwd=tmp_path)
    finally:
        taken.close()
    assert done.returncode == 0 and done.stderr == "", done.stderr


def test_a_diverged_run_keeps_its_rows_and_says_where(fmu_dir, tmp_path):
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "results.csv").write_text("an earlier run's\n")
    done = cli("run", "--set", "controller.k1=5", "--set", "controller.lambda1=5", "--set", "plant.m2=1e-6",
               "--set", "plant.J2=1e-9", "--stop-time", "1", "--no-plots", "--build-dir", str(fmu_dir), "--out", "o",
               cwd=tmp_path)
    line = one_line_error(done)
    assert line.startswith("ansftsmc run: error: component 'plant' at t = 0.001 s: fmi2DoStep failed"), line
    assert "the arm state became non-finite" in line
    assert line.endswith(f"; the 2 rows up to t = 0.001 s are in {Path('o') / 'results.csv'}"), line
    result = read_csv(tmp_path / "o" / "results.csv")
    assert list(result["time"]) == [0.0, 0.001] and "plant.q[2]" in result.dtype.names


def test_times_in_messages_have_no_float_noise():
    from cosim.master import shown, time_text
    t = 0.019000000000000003        # not 0.019: a time summed step by step
    assert repr(t) == "0.019000000000000003" and time_text(t) == "0.019"
    assert shown(f"the arm state became non-finite at t = {t!r}: [nan]") == "the arm state became non-finite at t = 0.019: [nan]"
    assert shown("diverged in the step from t=1.2000000000000002, start_time = 0.30000000000000004") == \
        "diverged in the step from t=1.2, start_time = 0.30000000000000004"      # only times
    assert time_text(1234.567) == "1234.567"      # a long run keeps its digits


@pytest.mark.slow   # a robot's FMUs built from its URDF (~4 s)
def test_a_link_without_inertia_is_warned_at_the_build_and_named_by_the_run(tmp_path):
    import re
    from ansftsmc.paper import SCENARIO_DIR
    from ansftsmc.robots import ROBOT_DIR
    urdf = re.sub(r'(<link name="link2">).*?(</link>)', r"\1\2", (ROBOT_DIR / "paper_two_link.urdf").read_text(),
                  flags=re.DOTALL)
    (tmp_path / "arm.urdf").write_text(urdf)
    done = cli("build", "--urdf", "arm.urdf", "--name", "NI", "--build-dir", "b", "--lean", "-q", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ("warning: arm.urdf: joint 'joint2' moves link 'link2', which carries no inertia (no"
                           " <inertial> on it or beyond it, no armature): M(q) is singular and the arm's FMUs fail at"
                           " their start; give link 'link2' an <inertial>\n")
    text = (SCENARIO_DIR / "ur5.toml").read_text().replace("UR5_", "NI_")
    (tmp_path / "ni.toml").write_text("\n".join(line for line in text.splitlines()
                                                if not re.search(r"\[[3-6]\]", line)) + "\n")
    line = one_line_error(cli("run", "ni.toml", "--no-plots", "--build-dir", "b", "--lean", cwd=tmp_path))
    assert line.startswith("ansftsmc run: error: component 'plant' during initialisation: fmi2GetReal failed"), line
    assert "the FMU logged: [Error] at t = 0: forward_dynamics: joint 'joint2' has articulated inertia 0.0" in line


def test_tune_says_what_to_widen_on_a_robot(tmp_path):
    from ansftsmc.cli import tune_hint
    gains = ("--gain k1 --gain k2 --gain lambda1 --gain lambda2 --gain eta=0.02:20 --gain 'b_hat_start[1]=0.1:20'"
             " --gain 'b_hat_start[2]=0.1:10' --settle 4.5 --weight 1e-9 --generations 8 --population 4 --seed 1")
    done = cli("tune", "--help", cwd=tmp_path)
    assert done.returncode == 0 and f"  ansftsmc tune ur5 {gains}\n" in done.stdout, done.stdout
    assert tune_hint("ur5", "UR5_ANSFTSMC.fmu").endswith(f"ur5_tuned.toml was found with wider ones:"
                                                         f" ansftsmc tune ur5 {gains}")
    assert "--controller NSFTSMC --gain b0=0:2" in tune_hint("ur5", "UR5_NSFTSMC.fmu")
    assert tune_hint("paper", "ANSFTSMC.fmu") is None       # the ranges were made for it


def test_run_says_where_it_wrote_the_results_and_how_many_rows(fmu_dir, tmp_path):
    done = cli("run", "paper", "--stop-time", "0.01", "--no-plots", "--build-dir", str(fmu_dir), "--out", "o",
               cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = len(read_csv(tmp_path / "o" / "results.csv"))
    assert f"wrote {Path('o') / 'results.csv'} ({rows} rows)" in done.stdout.splitlines()


def test_the_progress_bar_counts_in_the_commands_unit_on_a_terminal(monkeypatch):
    import io
    from ansftsmc.cli import _Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    progress = _Progress(False, "run")
    progress(0, 4)
    progress(4, 4)                      # done: the bar is closed
    assert progress.bar is None and "4/4" in terminal.getvalue() and "run" in terminal.getvalue()
    quiet = _Progress(True, "run")
    quiet(0, 4)
    assert quiet.bar is None and terminal.getvalue().count("4/4") == 1


def test_a_run_builds_the_shipped_robots_its_scenario_names_only():
    import argparse
    from ansftsmc.cli import _shipped_robots_of

    def robots(scenario, controller=None):
        return _shipped_robots_of(argparse.Namespace(scenario=scenario, controller=controller))
    assert robots("ur5") == ["UR5"] and robots("ur5", "NSTSMC") == ["UR5"]
    assert robots("paper") == [] and robots("paper", "CTC") == []


def test_a_sweep_says_how_many_runs_of_what_and_where_and_needs_something_to_vary(fmu_dir, tmp_path):
    line = one_line_error(cli("sweep", "--build-dir", str(fmu_dir), "--out", "s", cwd=tmp_path))
    assert line == "ansftsmc sweep: error: nothing to vary: give --vary and/or --grid"
    done = cli("sweep", "--vary", "plant.m2=uniform(1,2)", "--samples", "2", "--workers", "0", "--stop-time", "0.01",
               "--build-dir", str(fmu_dir), "--out", "s", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "2 runs of paper (0.01 s, h = 0.001 s) on this process" in done.stdout.splitlines()


def test_compare_writes_under_out_compare_by_default(fmu_dir, tmp_path, monkeypatch):
    # the default folder is named after the scenario, plain "compare" for the paper's
    from ansftsmc import cli as command_line
    monkeypatch.chdir(tmp_path)
    assert command_line.main(["compare", "--no-plots", "--stop-time", "0.01", "--build-dir", str(fmu_dir), "-q"]) == 0
    assert sorted(p.name for p in (tmp_path / "out" / "compare").iterdir()) == ["metrics.csv", "metrics.md"]


def test_each_search_and_study_command_takes_the_run_settings_and_its_output_folder():
    # what --help promises of tune and sweep: the run settings and --out (a dropped option is an error
    # only when that command runs, after its FMUs are built)
    from ansftsmc.cli import make_parser
    parser = make_parser()
    for command in ("tune", "sweep"):
        args = parser.parse_args([command, "--stop-time", "3", "--step-size", "0.002", "--out", "x"])
        assert (args.stop_time, args.step_size, args.out) == (3.0, 0.002, "x"), command
    assert parser.parse_args(["tune"]).out is None                       # out/tune_<scenario name>
    assert parser.parse_args(["sweep"]).out == str(Path("out") / "sweep")


def test_validating_a_tree_without_fmu_folders_fails(tmp_path):
    (tmp_path / "empty").mkdir()
    done = cli("validate", "--cross-check", "empty", cwd=tmp_path)
    # a report with exit code 1, not an error
    assert done.returncode == 1 and "empty: no FMU folder" in done.stdout and done.stderr == "", done.stderr
