"""What the documents show is what the code gives: the generated tables (ansftsmc/documented.py,
written by tools/update_docs.py) at their printed precision, and every scenario example (```toml)."""
import re
import shutil
from pathlib import Path

import pytest

from ansftsmc.documented import ROOT, TABLES, documented
from ansftsmc.paper import load
from ansftsmc.robots import build_robot, shipped_urdf
from cosim import simulate
from cosim.scenario import tomllib

pytestmark = pytest.mark.slow   # the documents' tables recomputed (the UR5 built)

DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
# NSFTSMC with delta = 0 switches its torque's sign at every sample: a difference in the last bit of
# any arithmetic (another CPU, libm or CPython) changes its sequence, so its row is chaotic
CHAOTIC = "NSFTSMC delta=0"


@pytest.fixture(scope="module")
def fmus(fmu_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("docs_fmus")
    for fmu in Path(fmu_dir).glob("*.fmu"):
        shutil.copy(fmu, folder)
    build_robot(shipped_urdf("ur5"), folder, name="UR5", log=lambda *_: None)
    return folder


def numbers(line):
    return [float(x) for x in re.findall(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])", line)]


@pytest.mark.parametrize("name", sorted(TABLES))
def test_each_generated_table_is_what_the_code_gives(fmus, name):
    document, table = TABLES[name]
    shown = documented(ROOT / document)
    assert name in shown, f"{document} has no generated table {name!r} (markers <!-- generated: {name} -->)"
    expected = table(fmus)
    shown_lines, expected_lines = shown[name].splitlines(), expected.splitlines()
    assert len(shown_lines) == len(expected_lines), f"{document}: run python tools/update_docs.py"
    for got, want in zip(shown_lines, expected_lines):
        if CHAOTIC in want:   # same row, each number within a factor of two
            assert got.split("|")[1] == want.split("|")[1]
            for a, b in zip(numbers(got.split("|", 3)[3]), numbers(want.split("|", 3)[3])):
                assert (a == b == 0) or 0.5 <= a / b <= 2.0, (got, want)
        else:
            assert got == want, f"{document}, table {name!r} differs from the code; run python tools/update_docs.py"


def toml_examples():
    for path in DOCUMENTS:
        for i, block in enumerate(re.findall(r"```toml\n(.*?)```", path.read_text(), re.DOTALL)):
            yield pytest.param(block, id=f"{path.name}-{i}")


@pytest.mark.parametrize("text", list(toml_examples()))
def test_every_scenario_example_loads_and_runs_as_written(fmu_dir, tmp_path, text):
    data = tomllib.loads(text)            # valid TOML, as written
    path = tmp_path / "example.toml"
    path.write_text(text)
    scenario = load(str(path), fmu_dir=fmu_dir)
    assert not scenario.open_inputs, scenario.open_inputs
    result = simulate(scenario.system, stop_time=0.01, step_size=scenario.step_size, master=scenario.master)
    assert len(result) == round(0.01 / scenario.step_size) + 1
    assert data.get("name") in (None, scenario.name)
