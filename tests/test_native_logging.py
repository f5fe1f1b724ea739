"""fmi2SetDebugLogging in a native FMU against its Python twin, the independent reference: the switch and the
categories filter a model's information messages (status OK) alike, and never its warnings (a gap the
mutation run of the C plumbing showed: no test turned logging on or named a category)."""
import ctypes
from pathlib import Path

import pytest

from ansftsmc.build import ROOT, build_fmu
from fmi_helpers import Instance

pytestmark = pytest.mark.slow   # a native and a Python FMU built


@pytest.fixture(scope="module")
def informer(tmp_path_factory):
    """tests/models/info_model.py's Informer: (Python FMU, native FMU)."""
    roots, directory = (Path(__file__).resolve().parent / "models", ROOT), tmp_path_factory.mktemp("informer")
    return [build_fmu("Informer", directory / kind, module="info_model", class_name="Informer", roots=roots,
                      force=True, log=lambda *_: None,
                      **({"native": True} if kind == "native" else {"self_contained": False}))
            for kind in ("python", "native")]


def run(path, switches):
    """The statuses and messages of a short run after each fmi2SetDebugLogging(on, categories) of ``switches``."""
    instance = Instance(path)
    try:
        record = []
        for k, (on, categories) in enumerate(switches):
            names = (ctypes.c_char_p * len(categories))(*[c.encode() for c in categories]) if categories else None
            record.append(instance.status("fmi2SetDebugLogging", on, len(categories), names))
            if k == 0:
                record.append(instance.initialize())
            for j, u in enumerate([1.0, -2.0]):
                t = 0.1 * (2 * k + j)
                record.append((instance.set_real({"u": u}), instance.do_step(t, 0.1)))
        record.append(list(instance.messages))
        return record
    finally:
        instance.free()


@pytest.mark.parametrize("switches", [
    [(False, [])], [(True, [])], [(True, ["logAll"])], [(True, ["logStatusWarning"])],
    [(True, ["logStatusError", "logAll"])], [(False, ["logAll"])],
    [(True, []), (False, []), (True, ["logStatusWarning"]), (True, ["logAll"])],
])
def test_debug_logging_filters_information_as_in_the_python_fmu(informer, switches):
    python, native = (run(path, switches) for path in informer)
    assert native == python
    assert any("is negative" in text for _, text in python[-1]), "warnings are always logged"
    if len(switches) == 1:   # information only when logging is on, in the category logAll or in any
        on, categories = switches[0]
        assert any(level == "OK" for level, _ in python[-1]) == (on and (not categories or "logAll" in categories))
