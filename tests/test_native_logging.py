"""fmi2SetDebugLogging in a native FMU against its Python twin, the independent reference: the switch and the
categories filter a model's information messages (status OK) alike, never its warnings, and each message
comes with the same category (gaps the mutation run of the C plumbing showed: no test turned logging on,
named a category or read one)."""
import ctypes
from pathlib import Path

import pytest

from ansftsmc.build import ROOT, build_fmu
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2StepFinishedTYPE)
from fmpy.logging import addLoggerProxy

pytestmark = pytest.mark.slow   # a native and a Python FMU built


@pytest.fixture(scope="module")
def informer(tmp_path_factory):
    """tests/models/info_model.py's Informer: (Python FMU, native FMU)."""
    roots, directory = (Path(__file__).resolve().parent / "models", ROOT), tmp_path_factory.mktemp("informer")
    return [build_fmu("Informer", directory / kind, module="info_model", class_name="Informer", roots=roots,
                      force=True, log=lambda *_: None,
                      **({"native": True} if kind == "native" else {"self_contained": False}))
            for kind in ("python", "native")]


def run(path, switches, tmp_path):
    """The statuses and messages (status, category, text) of a short run after each
    fmi2SetDebugLogging(on, categories) of ``switches``; the first one before initialisation."""
    description = read_model_description(str(path))
    messages = []

    def logger(env, instance, status, category, message):
        messages.append((status, category.decode(), message.decode()))

    fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path), str(tmp_path / path.parent.name)),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="x")
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory, callbacks.freeMemory = fmi2CallbackAllocateMemoryTYPE(calloc), fmi2CallbackFreeMemoryTYPE(free)
    callbacks.stepFinished = fmi2StepFinishedTYPE()
    addLoggerProxy(ctypes.byref(callbacks))
    fmu.instantiate(callbacks=callbacks, loggingOn=False)
    u = next(v.valueReference for v in description.modelVariables if v.name == "u")
    try:
        record = []
        for k, (on, categories) in enumerate(switches):
            names = (ctypes.c_char_p * len(categories))(*[c.encode() for c in categories]) if categories else None
            record.append(fmu.fmi2SetDebugLogging(fmu.component, on, len(categories), names))
            if k == 0:
                fmu.setupExperiment(startTime=0.0)
                fmu.enterInitializationMode()
                fmu.exitInitializationMode()
            for j, x in enumerate([1.0, -2.0]):
                fmu.setReal([u], [x])
                record.append(fmu.doStep(0.1 * (2 * k + j), 0.1))
        try:   # an error of the plumbing's: always logged, in its category
            fmu.setReal([u + 1000], [0.0])
        except FMICallException as exc:
            record.append(exc.status)
        return record, messages
    finally:
        fmu.freeInstance()


@pytest.mark.parametrize("switches", [
    [(False, [])], [(True, [])], [(True, ["logAll"])], [(True, ["logStatusWarning"])],
    [(True, ["logStatusError", "logAll"])], [(False, ["logAll"])],
    [(True, []), (False, []), (True, ["logStatusWarning"]), (True, ["logAll"])],
])
def test_debug_logging_filters_information_as_in_the_python_fmu(informer, switches, tmp_path):
    python, native = (run(path, switches, tmp_path) for path in informer)
    assert native == python       # the same messages, with the same status and category
    assert any(status == 1 and category == "logStatusWarning" for status, category, _ in python[1]), \
        "warnings are always logged"
    assert any(status == 3 and category == "logStatusError" for status, category, _ in python[1]), "and errors"
    if len(switches) == 1:   # information only when logging is on, in the category logAll or in any
        on, categories = switches[0]
        assert any(status == 0 for status, _, _ in python[1]) == (on and (not categories or "logAll" in categories))
