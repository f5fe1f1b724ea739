import os
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))
sys.path.insert(0, str(TESTS.parent / "tools"))

import setup_tests  # noqa: E402  (tools/: the Debian packages' one list and their detection)

pytest_plugins = ["pytester"]   # tests/test_setup_tests.py runs pytest on a test of its own


def pytest_runtest_setup(item):
    """@pytest.mark.requires_debian("package", ...): without the package the test is skipped saying
    what to install, and fails under CI=true, where the set-up installs it (a skip would hide it)."""
    for marker in item.iter_markers("requires_debian"):
        unknown = set(marker.args) - set(setup_tests.PACKAGES)
        if unknown or not marker.args:
            pytest.fail(f"requires_debian: {' '.join(sorted(unknown)) or 'no package'} not in tools/setup_tests.py's"
                        " PACKAGES, the one list", pytrace=False)
        absent = setup_tests.missing(marker.args)
        if absent:
            message = (f"needs Debian's {' '.join(absent)} ({setup_tests.install_hint(absent)},"
                       f" or run tools/setup_tests.py as root)")
            if os.environ.get("CI") == "true":
                pytest.fail(f"CI: {message}", pytrace=False)
            pytest.skip(message)


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The project's FMUs, built once per test session from the current sources."""
    from ansftsmc.build import build_all

    directory = tmp_path_factory.mktemp("fmus")
    build_all(directory, force=True, log=lambda *_: None)
    return directory


@pytest.fixture(scope="session")
def lean_build(tmp_path_factory):
    """``lean_build(*models)``: the folder of the project's lean FMUs (no CPython inside) with those
    models (all without any) built into it from the current sources, each once per session; so that
    a quick test that needs three of them does not wait for all six."""
    from ansftsmc.build import MODELS, build_all

    directory = tmp_path_factory.mktemp("lean_fmus")
    built = set()

    def build(*models):
        wanted = [m for m in (models or [model.name for model in MODELS]) if m not in built]
        if wanted:
            build_all(directory, force=True, models=wanted, log=lambda *_: None, self_contained=False)
            built.update(wanted)
        return directory
    return build


@pytest.fixture(scope="session")
def lean_fmu_dir(lean_build):
    """The project's lean FMUs, all of them, built once per test session."""
    return lean_build()
