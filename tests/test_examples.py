"""The scripts in examples/ run as a user would run them, and say what they should."""
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow   # the example scripts

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run(name, fmu_dir, tmp_path):
    done = subprocess.run([sys.executable, str(EXAMPLES / name), str(fmu_dir)], capture_output=True, text=True,
                          timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_own_fmpy_loop(fmu_dir, tmp_path):
    out = run("own_fmpy_loop.py", fmu_dir, tmp_path)
    e1 = float(out.split("e1 = ")[1].split(" rad")[0])
    assert abs(e1) < 0.1  # tanh law on a 20 % heavier link 2 follows a sine within 0.1 rad


def test_step_reference(fmu_dir, tmp_path):
    out = run("step_reference.py", fmu_dir, tmp_path)
    settle = float(out.split("after ")[1].split(" s")[0])
    assert 0 < settle < 2.0


def test_mass_robustness(fmu_dir, tmp_path):
    rows = [line.split() for line in run("mass_robustness.py", fmu_dir, tmp_path).splitlines()[1:]]
    table = {(float(m2), switching): float(error) for m2, switching, error, _ in rows}
    assert len(table) == 8
    # docs/scenarios.md: law (22) holds 1e-4 rad up to 2 kg (+67 % mass)
    assert table[(1.5, "sign")] < 1e-4 and table[(2.0, "sign")] < 1e-4
    assert table[(3.0, "sign")] > table[(2.0, "sign")]


def test_closed_loop_container(fmu_dir, tmp_path):
    out = run("closed_loop_container.py", fmu_dir, tmp_path)
    assert float(out.split("from our Jacobi master: ")[1].split(" rad")[0]) <= 1e-9
