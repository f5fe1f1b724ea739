import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The project's FMUs, built once per test session from the current sources."""
    from ansftsmc.build import build_all

    directory = tmp_path_factory.mktemp("fmus")
    build_all(directory, force=True, log=lambda *_: None)
    return directory


@pytest.fixture(scope="session")
def lean_fmu_dir(tmp_path_factory):
    """The project's lean FMUs (no CPython inside), built once per test session."""
    from ansftsmc.build import build_all

    directory = tmp_path_factory.mktemp("lean_fmus")
    build_all(directory, force=True, log=lambda *_: None, self_contained=False)
    return directory
