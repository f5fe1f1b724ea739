"""``--native`` on the command line: the native C FMUs built into build/native and used by every command, their
results equal to the Python FMUs' (the independent reference) bit for bit; a model that cannot be built natively
said in one line per model, never replaced by its Python twin in silence."""
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from ansftsmc.build import NATIVE_BUILD_DIR, BuildError
from ansftsmc.models import BY_NAME, CONTROLLERS

NATIVE_TOOL = "(fmu_build.native)"


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "ansftsmc", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


@pytest.fixture(scope="module")
def native(tmp_path_factory):
    """``ansftsmc build --native`` in a fresh folder (its default build folder): (folder, the finished command).
    The tests run their commands from a folder as deep (tmp_path), where these FMUs are up to date."""
    cwd = tmp_path_factory.mktemp("native_cwd")
    return cwd, cli("build", "--native", cwd=cwd)


@pytest.fixture(scope="module")
def native_dir(native):
    return native[0] / NATIVE_BUILD_DIR


@pytest.fixture(scope="module")
def not_native(native):
    """The registry's models that cannot be built natively yet (their warnings), in registry order."""
    return [line.split(".fmu:")[0].removeprefix("warning: ") for line in native[1].stderr.splitlines()
            if line.startswith("warning: ")]


def is_native(path):
    return NATIVE_TOOL in read_model_description(str(path)).generationTool


def test_build_native_builds_each_model_or_says_in_one_line_why_not(native, native_dir, not_native):
    cwd, done = native
    lines = done.stderr.splitlines()
    built = [name for name in BY_NAME if name not in not_native]
    assert set(not_native) <= set(BY_NAME) and built, done.stderr
    for name in BY_NAME:
        warnings = [line for line in lines if line.startswith(f"warning: {name}.fmu: not built natively: ")]
        assert len(warnings) == (name in not_native), name
        assert (native_dir / f"{name}.fmu").is_file() == (name not in not_native)
    for name in built:
        assert is_native(native_dir / f"{name}.fmu") and f"built {NATIVE_BUILD_DIR / name}.fmu" in done.stdout
    assert "Traceback" not in done.stderr
    if not_native:       # told, in the usual last line of an error, with exit status 2
        assert done.returncode == 2 and len(lines) == len(not_native) + 1
        assert lines[-1] == (f"ansftsmc build: error: {len(not_native)} of {len(BY_NAME)} FMUs cannot be built"
                             f" natively yet: {', '.join(n + '.fmu' for n in not_native)} (the warnings above say"
                             f" why); the other {len(built)} are in {NATIVE_BUILD_DIR}; without --native all are"
                             " built as Python FMUs")
    else:
        assert done.returncode == 0 and done.stderr == ""
    again = cli("build", "--native", cwd=cwd)      # up to date: nothing built, the same lines
    assert again.returncode == done.returncode and again.stdout == "" and again.stderr == done.stderr


def test_the_native_and_python_fmus_share_file_names_and_variables(fmu_dir, native_dir, not_native):
    for name in BY_NAME:
        if name in not_native:
            continue
        native_md, python_md = (read_model_description(str(d / f"{name}.fmu")) for d in (native_dir, fmu_dir))
        assert [(v.name, v.valueReference, v.causality, str(v.start)) for v in native_md.modelVariables] == \
            [(v.name, v.valueReference, v.causality, str(v.start)) for v in python_md.modelVariables]
        assert (native_dir / f"{name}.fmu").stat().st_size < (fmu_dir / f"{name}.fmu").stat().st_size


@pytest.fixture
def failing(monkeypatch):
    """Make the native build of the named models fail with a two-line reason, whatever the native backend can
    build today; the others are taken as built (their FMUs in the build folder, if any)."""
    import fmu_build

    def use(*names):
        def build(source, build_dir, *, version, backend="python", force=False, log=print, **options):
            assert backend == "native"
            if source.identifier in names:
                raise BuildError("out of reach\nsecond line")
            return Path(build_dir) / f"{source.identifier}.fmu"
        monkeypatch.setattr(fmu_build, "build_fmu", build)
    return use


def test_each_model_that_cannot_be_native_is_one_line_and_the_build_exits_2(failing, tmp_path, capsys):
    from ansftsmc import cli as command_line
    failing("NSTSMC", "CTC")
    assert command_line.main(["build", "--native", "--build-dir", str(tmp_path), "-q"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.splitlines() == [
        "warning: NSTSMC.fmu: not built natively: out of reach",
        "warning: CTC.fmu: not built natively: out of reach",
        f"ansftsmc build: error: 2 of {len(BY_NAME)} FMUs cannot be built natively yet: NSTSMC.fmu, CTC.fmu (the"
        f" warnings above say why); the other {len(BY_NAME) - 2} are in {tmp_path}; without --native all are built"
        " as Python FMUs"]
    failing()
    assert command_line.main(["build", "--native", "--build-dir", str(tmp_path), "-q"]) == 0
    assert capsys.readouterr() == ("", "")


def test_a_urdf_robot_natively_one_line_per_model(failing, tmp_path, capsys):
    from ansftsmc import cli as command_line
    from ansftsmc.robots import ROBOT_MODELS, shipped_urdf
    failing("UR5_Arm", "UR5_NSTSMC")
    assert command_line.main(["build", "--native", "--urdf", str(shipped_urdf("ur5")), "--name", "UR5",
                              "--build-dir", str(tmp_path), "-q"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "warning: UR5_Arm.fmu: not built natively: out of reach",
        "warning: UR5_NSTSMC.fmu: not built natively: out of reach",
        f"ansftsmc build: error: 2 of {len(ROBOT_MODELS)} FMUs cannot be built natively yet: UR5_Arm.fmu,"
        f" UR5_NSTSMC.fmu (the warnings above say why); the other {len(ROBOT_MODELS) - 2} are in {tmp_path};"
        " without --native all are built as Python FMUs"]


def test_the_models_exception_while_traced_is_a_build_error_saying_where(monkeypatch, tmp_path, capsys):
    # the model's code raising on symbols (a check of a traced value): its reason, its traced values as such
    import fmu_build
    from ansftsmc import cli as command_line
    from ansftsmc.build import build_fmu

    def traced(*args, **kwargs):
        raise ValueError("mass of body 'link': expected a finite number, got \x0031\x00")
    line = traced.__code__.co_firstlineno + 1
    monkeypatch.setattr(fmu_build, "build_fmu", traced)
    with pytest.raises(BuildError) as error:
        build_fmu("CTC", tmp_path, native=True)
    assert str(error.value) == (f"ValueError at tests/test_native_cli.py:{line} while traced: mass of body 'link':"
                                " expected a finite number, got <traced value>")
    assert isinstance(error.value.__cause__, ValueError)       # --debug shows the model's traceback
    assert command_line.main(["build", "--native", "--build-dir", str(tmp_path), "-q"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == f"warning: TwoLinkArm.fmu: not built natively: {error.value}"
    assert lines[-1].endswith("(the warnings above say why); none was built; without --native all are built as"
                              " Python FMUs") and len(lines) == len(BY_NAME) + 1


def test_native_goes_with_neither_lean_nor_update_references(tmp_path):
    done = cli("build", "--native", "--lean", cwd=tmp_path)
    assert done.returncode == 2 and done.stdout == "" and done.stderr == (
        "ansftsmc build: error: --native and --lean exclude each other: a native FMU has no Python inside, lean or"
        " not\n")
    done = cli("cross-check", "--update-references", "--native", cwd=tmp_path)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "Python FMUs, the reference" in done.stderr
    assert not (tmp_path / "build").exists()


def test_a_loop_command_names_the_fmu_it_needs_that_cannot_be_native(failing, native_dir, tmp_path, capsys):
    from ansftsmc import cli as command_line
    failing("CTC")
    common = ["--native", "--build-dir", str(native_dir), "-q"]
    for argv in (["run", "--controller", "CTC", "--stop-time", "0.1", "--no-plots", "--out", str(tmp_path / "r")],
                 ["sweep", "--controller", "CTC", "--vary", "plant.m2=uniform(1,2)", "--out", str(tmp_path / "s")],
                 ["tune", "--controller", "CTC", "--out", str(tmp_path / "t")],
                 ["export-ssp", "--controller", "CTC", "-o", str(tmp_path / "loop.ssp")],
                 ["compare", "--no-plots", "--out", str(tmp_path / "c")]):
        assert command_line.main([*argv, *common]) == 2, argv
        assert capsys.readouterr() == ("", f"ansftsmc {argv[0]}: error: --native: CTC.fmu cannot be built natively"
                                           " yet: out of reach; without --native the command runs its Python FMU\n")
    assert not (tmp_path / "r").exists() or not (tmp_path / "r" / "results.csv").exists()
    assert not (tmp_path / "loop.ssp").exists()
    # FMUs that fail alike: one clause
    others = [c for c in CONTROLLERS if c != "ANSFTSMC"]
    failing(*others)
    assert command_line.main(["compare", "--no-plots", "--out", str(tmp_path / "c"), *common]) == 2
    assert capsys.readouterr().err == (f"ansftsmc compare: error: --native: {', '.join(c + '.fmu' for c in others)}"
                                       " cannot be built natively yet: out of reach; without --native the command"
                                       " runs their Python FMUs\n")
    # a loop that needs none of them runs
    assert command_line.main(["run", "paper", "--stop-time", "0.01", "--no-plots", "--out", str(tmp_path / "r"),
                              *common]) == 0


def test_run_native_writes_the_python_fmus_results_to_the_bit(fmu_dir, native, tmp_path):
    # no --build-dir: --native takes build/native (the fixture's); the Python FMUs' run is the reference
    cwd, _ = native
    done = cli("run", "paper", "--native", "--stop-time", "0.5", "--no-plots", "--out", str(tmp_path / "n"), cwd=cwd)
    assert done.returncode == 0 and "built" not in done.stdout, done.stderr
    reference = cli("run", "paper", "--stop-time", "0.5", "--no-plots", "--build-dir", str(fmu_dir),
                    "--out", str(tmp_path / "p"), cwd=tmp_path)
    assert reference.returncode == 0, reference.stderr
    native_csv, python_csv = (tmp_path / d / "results.csv" for d in ("n", "p"))
    assert native_csv.read_text() == python_csv.read_text()       # every column, every digit (%.17g)
    assert len(native_csv.read_text().splitlines()) == 502
    assert done.stdout.replace(str(native_csv), str(python_csv)) == reference.stdout     # the metrics


def test_compare_native_equals_python_over_the_native_controllers(fmu_dir, native_dir, not_native, tmp_path,
                                                                    monkeypatch, capsys):
    # the registry's controllers that build natively (all of them, once the others do)
    from ansftsmc import cli as command_line
    import ansftsmc.compare as comparison
    cases = {label: case for label, case in comparison.CASES.items() if Path(case[0]).stem not in not_native}
    monkeypatch.setattr(comparison, "CASES", cases)
    monkeypatch.chdir(tmp_path)
    for name, directory, flags in (("n", native_dir, ["--native"]), ("p", fmu_dir, [])):
        assert command_line.main(["compare", *flags, "--build-dir", str(directory), "--stop-time", "0.5",
                                  "--no-plots", "-q", "--out", name]) == 0, capsys.readouterr().err
    assert len(cases) >= 2 and (tmp_path / "n" / "metrics.csv").read_text() == (tmp_path / "p" / "metrics.csv").read_text()


def test_compare_native_with_a_controller_that_cannot_be_native_is_one_line(not_native, native, tmp_path):
    controllers = [c for c in CONTROLLERS if c in not_native]
    done = cli("compare", "--native", "--build-dir", str(native[0] / NATIVE_BUILD_DIR), "--stop-time", "0.1",
               "--no-plots", "-q", "--out", "c", cwd=tmp_path)
    if not controllers:
        assert done.returncode == 0, done.stderr
        return
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert done.stderr.startswith(f"ansftsmc compare: error: --native: {controllers[0]}.fmu")
    assert all(f"{c}.fmu" in done.stderr for c in controllers) and "ANSFTSMC.fmu" not in done.stderr


@pytest.mark.slow      # a dask cluster
def test_sweep_native_ships_the_native_fmus_to_dask_workers_and_equals_python(fmu_dir, native_dir, tmp_path):
    study = ["sweep", "--vary", "plant.m2=uniform(1.2,1.8)", "--grid", "controller.k1=2:3:2", "--samples", "2",
             "--stop-time", "0.3", "--workers", "1", "-q"]
    native_run = cli(*study, "--native", "--build-dir", str(native_dir), "--out", "n", cwd=tmp_path)
    python_run = cli(*study, "--build-dir", str(fmu_dir), "--out", "p", cwd=tmp_path)
    assert native_run.returncode == 0 and python_run.returncode == 0, native_run.stderr + python_run.stderr
    samples = [(tmp_path / d / "samples.csv").read_text() for d in ("n", "p")]
    assert samples[0] == samples[1] and len(samples[0].splitlines()) == 5 and ",\n" in samples[0]   # no error
    from cosim.cluster import ship
    from ansftsmc.paper import paper_system
    shipped = ship(paper_system(native_dir))       # what the workers got: the native FMUs, by digest
    assert sorted(map(len, shipped.fmus.values())) == sorted(
        (native_dir / f"{m}.fmu").stat().st_size for m in ("ANSFTSMC", "TwoLinkArm", "PaperTrajectory"))


@pytest.mark.slow      # many co-simulations
def test_tune_native_finds_the_python_fmus_gains(fmu_dir, native_dir, tmp_path):
    search = ["tune", "--gain", "k1", "--gain", "lambda1", "--generations", "1", "--population", "2",
              "--stop-time", "0.3", "--settle", "0.1", "--workers", "0", "-q"]
    runs = [cli(*search, *flags, "--out", d, cwd=tmp_path) for d, flags in
            (("n", ["--native", "--build-dir", str(native_dir)]), ("p", ["--build-dir", str(fmu_dir)]))]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr + runs[1].stderr
    assert runs[0].stdout == runs[1].stdout and runs[0].stdout.startswith("best J = ")
    assert (tmp_path / "n" / "history.csv").read_text() == (tmp_path / "p" / "history.csv").read_text()


def test_export_ssp_native_carries_the_native_fmus_which_run_as_the_python_loop(fmu_dir, native_dir, tmp_path):
    from ansftsmc.paper import paper_system
    from cosim import simulate
    done = cli("export-ssp", "--native", "--build-dir", str(native_dir), "-o", "loop.ssp", "-q", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    files = {"controller": "ANSFTSMC.fmu", "plant": "TwoLinkArm.fmu", "reference": "PaperTrajectory.fmu"}
    loop = tmp_path / "loop"
    loop.mkdir()
    with zipfile.ZipFile(tmp_path / "loop.ssp") as archive:
        for component, name in files.items():
            data = archive.read(f"resources/{component}.fmu")
            assert data == (native_dir / name).read_bytes(), component
            (loop / name).write_bytes(data)
    got, expected = (simulate(paper_system(d), stop_time=0.5) for d in (loop, fmu_dir))
    assert got.dtype == expected.dtype
    for name in expected.dtype.names:
        assert np.array_equal(got[name], expected[name]), name


def test_cross_check_native_writes_a_tree_of_the_native_fmus_that_replays_the_references_exactly(
        native_dir, not_native, tmp_path):
    done = cli("cross-check", "xc", "--native", "--build-dir", str(native_dir), cwd=tmp_path)
    assert done.returncode == (2 if not_native else 0), done.stderr
    warned = [line.split(".fmu: not built natively: ")[0].removeprefix("warning: ")
              for line in done.stderr.splitlines() if line.startswith("warning: ")]
    assert warned == not_native
    models = sorted(p.parent.name for p in (tmp_path / "xc").rglob("*.fmu"))
    assert models == sorted(name for name in BY_NAME if name not in not_native)
    for fmu in (tmp_path / "xc").rglob("*.fmu"):
        assert is_native(fmu)
        assert "Linux x86-64 with libc and libm: a native C FMU" in (fmu.parent / "ReadMe.txt").read_text()
    # the committed references are the Python FMUs': replayed with no difference at all
    checked = cli("validate", "--cross-check", "xc", "--tolerance", "0", cwd=tmp_path)
    assert checked.returncode == 0, checked.stdout
    assert checked.stdout.count(": OK") == len(models) and "max |diff| 0)" in checked.stdout


def test_validate_native_validates_each_native_fmu(native_dir, not_native, tmp_path):
    done = cli("validate", "--native", "--build-dir", str(native_dir), cwd=tmp_path)
    assert done.returncode == (2 if not_native else 0), done.stderr
    assert done.stdout.count(": OK") == len(BY_NAME) - len(not_native)
    assert [line.split(".fmu")[0].removeprefix("warning: ") for line in done.stderr.splitlines()
            if line.startswith("warning: ")] == not_native


def test_the_fmu_page_names_the_models_that_build_natively_today(not_native):
    text = (Path(__file__).resolve().parent.parent / "docs" / "fmus.md").read_text()
    stated = re.search(r"Every model builds natively: (.*?), and a\s+URDF", text, re.DOTALL).group(1)
    assert re.findall(r"`(\w+)`", stated) == [name for name in BY_NAME if name not in not_native]
