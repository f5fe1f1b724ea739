"""The shim under the call sequences of real C hosts (tests/c_host/shim_host.c; no Python in
the host process but the libpython the shim loads, except where the host itself is Python).

Each test would fail on a shim without the guard it tests: double free on a second
fmi2FreeInstance, crashes on calls with a freed handle or after Python was finalised, stale
handles reaching a new instance, a Python thread state created and destroyed on every call.
"""
import shutil
import subprocess
import sys
import sysconfig
import urllib.parse
from pathlib import Path

import fmpy
import pytest
from fmpy import extract, read_model_description

from fmi_helpers import ERROR, OK, Instance

HOST_SOURCE = Path(__file__).resolve().parent / "c_host" / "shim_host.c"
LIBPYTHON = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")

# every instance function shim_host.c calls in every_call(), in its order
INSTANCE_FUNCTIONS = [
    "fmi2Terminate", "fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2GetInteger", "fmi2SetInteger",
    "fmi2GetBoolean", "fmi2SetBoolean", "fmi2GetString", "fmi2SetString", "fmi2SetupExperiment",
    "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Reset", "fmi2CancelStep", "fmi2GetStatus",
    "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
    "fmi2SetDebugLogging", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate", "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
]
PYTHON_GONE = "refused, the Python interpreter of this FMU has been finalised"


class Run:
    """What shim_host printed: ``values`` {what: int}, ``logs`` (logger lines), ``rc``, ``output``."""

    def __init__(self, done):
        self.rc = done.returncode
        self.output = done.stdout + done.stderr
        self.values, self.logs = {}, []
        for line in done.stdout.splitlines():
            if line.startswith("log "):
                self.logs.append(line[4:])
            elif line.rpartition(" ")[2].lstrip("-").isdigit():
                what, _, value = line.rpartition(" ")
                self.values[what] = int(value)

    def __getitem__(self, what):
        assert what in self.values, f"no '{what}' in the output of the host:\n{self.output}"
        return self.values[what]

    def assert_finished(self):
        assert self.rc == 0 and self.values.get("done") == 0, f"exit code {self.rc}:\n{self.output}"
        assert "double free" not in self.output and "FAILED" not in self.output, self.output


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    compiler = shutil.which("gcc") or shutil.which("cc")
    assert compiler, "a C compiler is needed for the C-host tests (and for the FMU shim)"
    path = tmp_path_factory.mktemp("shim_host") / "shim_host"
    done = subprocess.run([compiler, "-O1", "-Wall", "-o", str(path), str(HOST_SOURCE),
                           f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-ldl", "-lpthread"],
                          capture_output=True, text=True)
    assert done.returncode == 0 and "warning" not in done.stderr, done.stderr
    return path


def unzip_fmus(fmu_dir, unzipped):
    """{model: (unzip directory, guid, {variable: value reference})}"""
    result = {}
    for model in ("TwoLinkArm", "ANSFTSMC", "PaperTrajectory"):
        md = read_model_description(str(fmu_dir / f"{model}.fmu"))
        directory = extract(str(fmu_dir / f"{model}.fmu"), unzipdir=str(unzipped / model))
        result[model] = (directory, md.guid, {v.name: v.valueReference for v in md.modelVariables})
    arm = result["TwoLinkArm"][2]
    assert (arm["tau[1]"], arm["tau[2]"], arm["q[1]"], arm["q[2]"]) == (0, 1, 4, 5)  # as shim_host.c assumes
    return result


@pytest.fixture(scope="module")
def fmus(fmu_dir, tmp_path_factory):
    """The self-contained FMUs, unzipped (see unzip_fmus)."""
    return unzip_fmus(fmu_dir, tmp_path_factory.mktemp("unzipped"))


@pytest.fixture(scope="module")
def lean_fmus(lean_build, tmp_path_factory):
    """The lean FMUs, unzipped: pythonfmu starts and finalises Python in a C host."""
    return unzip_fmus(lean_build("TwoLinkArm", "ANSFTSMC", "PaperTrajectory"), tmp_path_factory.mktemp("unzipped_lean"))


def run(host, fmus, mode, *args, model="TwoLinkArm", other=None):
    directory, guid, _ = fmus[model]
    extra = list(fmus[other][:2]) if other else []
    done = subprocess.run([str(host), mode, directory, guid, *extra, *map(str, args)],
                          capture_output=True, text=True, timeout=300)
    return Run(done)


def test_second_free_instance_is_harmless_and_the_pool_holds_no_instance_twice(host, fmus):
    done = run(host, fmus, "free-twice")
    done.assert_finished()
    assert done["second-free"] == 0
    # the two next instances are two instances, both working (the old shim pooled the freed
    # one twice and handed it to both: b's initialisation then failed)
    assert done["distinct"] == 1
    assert (done["a-exit-init"], done["b-exit-init"], done["a-equals-b"]) == (OK, OK, 1)


def test_every_call_on_a_freed_null_or_junk_handle_is_fmi2error(host, fmus):
    done = run(host, fmus, "after-free")
    done.assert_finished()
    assert done["exit-init"] == OK
    for label in ("freed", "null", "junk"):
        statuses = {what[len(label) + 1:].split("(")[0]: status for what, status in done.values.items()
                    if what.startswith(label + " ")}
        assert statuses.pop("fmi2FreeInstance") == 0  # printed after the (void) call returned
        assert statuses == {name: ERROR for name in INSTANCE_FUNCTIONS}, label
    assert done.logs == []  # nothing to log to: a freed handle has no logger any more


def test_omsimulator_sequence_after_a_rejected_parameter(host, fmus):
    # OMSimulator, after fmi2ExitInitializationMode fails: fmi2FreeInstance, fmi2Terminate on the
    # freed handle, fmi2FreeInstance again; later it unloads the FMU.  The old shim pooled the
    # instance twice and aborted ("free(): double free detected in tcache 2") at the unload.
    vr_a = fmus["ANSFTSMC"][2]["a"]
    done = run(host, fmus, "omsimulator", vr_a, model="ANSFTSMC")
    done.assert_finished()
    assert done["exit-init"] == ERROR
    assert "[controller 3 logStatusError] parameter a = 0.5 is out of range; it must lie in (1.0, inf)" in done.logs
    assert done["terminate-freed"] == ERROR
    assert done["free-again"] == 0
    assert (done["new-exit-init"], done["new-terminate"], done["dlclose"]) == (OK, OK, 0)


def test_calls_after_the_host_finalised_python(host, fmus):
    # The host is a Python program (as with OMSimulator's Python module): it initialised Python,
    # finalised it at the end of the script, and its static destructors then call the FMU.
    # (In a C host, libpython is loaded by the shim and initialised by pythonfmu on a thread of
    # its own, which is the only thread that can finalise it; see the next test.)
    done = run(host, fmus, "finalize", LIBPYTHON)
    done.assert_finished()
    assert (done["finalize"], done["initialized"]) == (0, 0)
    for what in ("terminate", "step-after", "get-after", "reset-after"):
        assert done[what] == ERROR, what
    assert (done["free"], done["instantiate-null"]) == (0, 1)
    for function in ("fmi2Terminate", "fmi2DoStep", "fmi2GetReal", "fmi2Reset", "fmi2FreeInstance"):
        assert f"[late 3 logStatusError] {function}: {PYTHON_GONE}" in done.logs
    assert f"[new 3 logStatusError] fmi2Instantiate: {PYTHON_GONE}" in done.logs


@pytest.mark.slow   # the only quick test that needed lean FMUs: three built (~5 s)
def test_calls_from_an_exit_handler_after_pythonfmu_finalised_python(host, lean_fmus):
    # A C host whose exit handler (a static destructor, registered before the FMU was loaded)
    # frees its instances: with a lean FMU, pythonfmu's own static destructor has finalised
    # Python by then.
    done = run(host, lean_fmus, "exit-handler")
    assert done.rc == 0 and done.values.get("exit-handler-done") == 0, done.output
    assert done["initialized"] == 0
    for what in ("terminate", "step-after", "get-after"):
        assert done[what] == ERROR, what
    assert (done["free"], done["instantiate-null"]) == (0, 1)
    assert f"[late 3 logStatusError] fmi2Terminate: {PYTHON_GONE}" in done.logs


def test_calls_from_an_exit_handler_work_with_a_self_contained_fmu(host, fmus):
    # The runtime a self-contained FMU starts is never finalised (other FMUs of the process may
    # use it): the same exit handler's calls just work.
    done = run(host, fmus, "exit-handler")
    assert done.rc == 0 and done.values.get("exit-handler-done") == 0, done.output
    assert done["initialized"] == 1
    assert (done["terminate"], done["get-after"]) == (OK, OK)
    assert done["step-after"] == ERROR   # a step after fmi2Terminate is the model's error, as in any FMU
    assert any("fmi2DoStep" in line and "terminated" in line for line in done.logs), done.logs
    assert (done["free"], done["instantiate-null"]) == (0, 0)
    assert not any(PYTHON_GONE in line for line in done.logs), done.logs


def test_stale_handle_of_a_freed_instance_does_not_reach_the_next_instance(host, fmus):
    done = run(host, fmus, "reissue")
    done.assert_finished()
    # the shim never hands out an address twice (see "Handles" in fmu_build/python/shim/handles.c): B, which gets
    # A's pooled instance, has another handle, and calls on A's handle are refused
    assert done["same-address"] == 0
    assert (done["stale-set"], done["stale-step"], done["stale-terminate"]) == (ERROR, ERROR, ERROR)
    assert (done["b-step"], done["b-get"], done["b-untouched"]) == (OK, OK, 1)


def test_handle_of_another_fmu_is_refused(host, fmus):
    done = run(host, fmus, "foreign", other="PaperTrajectory")
    done.assert_finished()
    assert (done["foreign-step"], done["foreign-get"], done["foreign-terminate"]) == (ERROR, ERROR, ERROR)
    assert (done["ref-step"], done["arm-step"]) == (OK, OK)  # both instances unharmed


# ---- fmi2Instantiate's arguments (pythonfmu crashes on a NULL or an unreadable resource location) ----

@pytest.fixture(scope="module")
def awkward_arm(fmu_dir, tmp_path_factory):
    """TwoLinkArm unzipped below a folder whose name needs percent-encoding: space, '#', 'é', '%'."""
    md = read_model_description(str(fmu_dir / "TwoLinkArm.fmu"))
    directory = extract(str(fmu_dir / "TwoLinkArm.fmu"),
                        unzipdir=str(tmp_path_factory.mktemp("uri") / "a b#1 é 100%" / "arm"))
    return Path(directory), md.guid


def instantiate(host, arm, uri, name="arm", fmu_type=1, guid=None):
    directory, right_guid = arm
    return run(host, {"TwoLinkArm": (str(directory), guid or right_guid, None)}, "instantiate", name,
               fmu_type, uri)


@pytest.mark.parametrize("form", ["encoded", "one slash", "localhost", "as written", "trailing slash",
                                  "spaces only"])
def test_every_form_of_a_file_uri_reaches_the_resources(host, awkward_arm, form):
    # RFC 8089 forms, percent-encoded (the space, '#', 'é' and '%' as %20, %23, %C3%A9, %25), and
    # the unencoded path some hosts pass; pythonfmu alone reads only the last one and crashes on the rest
    resources = (awkward_arm[0] / "resources").as_posix()
    encoded = urllib.parse.quote(resources)
    assert "%20" in encoded and "%23" in encoded and "%C3%A9" in encoded and "%25" in encoded
    uri = {"encoded": "file://" + encoded, "one slash": "file:" + encoded, "localhost": "file://localhost" + encoded,
           "as written": "file://" + resources, "trailing slash": "file://" + encoded + "/",
           "spaces only": "file://" + resources.replace(" ", "%20")}[form]
    done = instantiate(host, awkward_arm, uri)
    done.assert_finished()
    assert (done["instance"], done["init"], done["step"]) == (1, OK, OK), done.output


@pytest.mark.parametrize("name, fmu_type, uri, guid, message", [
    ("arm", 1, "NULL", None, "fmuResourceLocation is NULL"),
    ("arm", 1, "http://example.com/arm/resources", None, "is not a file URI"),
    ("arm", 1, "file://server/arm/resources", None, 'names host "server": only local files can be read'),
    ("arm", 1, "file:///nowhere/resources", None, "/nowhere/resources is not this FMU's resources folder"),
    ("arm", 1, "relative/resources", None, "is not a file URI"),
    ("arm", 1, "file:relative/resources", None, "has no absolute path"),
    ("NULL", 1, None, None, "instanceName is NULL or empty"),
    ("", 1, None, None, "instanceName is NULL or empty"),
    ("arm", 0, None, None, "fmuType must be fmi2CoSimulation"),
    ("arm", 1, None, "{00000000-0000-0000-0000-000000000000}", "fmuGUID \"{00000000-0000-0000-0000-000000000000}\""
                                                              " is not this FMU's"),
    ("arm", 1, None, "NULL", "fmuGUID \"(NULL)\" is not this FMU's"),
])
def test_bad_instantiate_arguments_are_refused_with_a_message(host, awkward_arm, name, fmu_type, uri, guid, message):
    if uri is None:
        uri = (awkward_arm[0] / "resources").as_uri()
    done = instantiate(host, awkward_arm, uri, name=name, fmu_type=fmu_type, guid=guid)
    done.assert_finished()
    assert done["instance"] == 0
    assert len(done.logs) == 1 and " 3 logStatusError] fmi2Instantiate: " in done.logs[0] and message in done.logs[0], \
        done.logs


@pytest.mark.parametrize("folder", ["another FMU's", "without the model script"])
def test_resources_of_another_fmu_or_without_the_model_script_are_refused(host, fmus, tmp_path, folder):
    # pythonfmu imports the script slavemodule.txt names: with another FMU's resources this FMU
    # became that FMU's model under its own GUID; without the script pythonfmu segfaulted the host
    directory, guid, _ = fmus["TwoLinkArm"]
    if folder == "another FMU's":
        resources = Path(fmus["PaperTrajectory"][0]) / "resources"
    else:
        resources = tmp_path / "broken" / "resources"
        shutil.copytree(Path(directory) / "resources", resources)
        (resources / ((resources / "slavemodule.txt").read_text().strip() + ".py")).unlink()
    done = instantiate(host, (Path(directory), guid), resources.as_uri())
    done.assert_finished()
    assert done["instance"] == 0
    assert len(done.logs) == 1 and "is not this FMU's resources folder" in done.logs[0], done.logs


def test_concurrent_instances_on_host_threads_match_a_sequential_run(host, fmus):
    done = run(host, fmus, "threads", 4, 2000)
    done.assert_finished()
    assert (done["identical"], done["moved"]) == (1, 1)  # bit for bit
    # each host thread kept one Python thread state over its 2000 steps (the old shim: none
    # between calls, a new one in every call) ...
    assert done["threads-kept-state"] == 4
    # ... and the thread states of the exited threads were deleted
    assert done["thread-states-left"] == 0


def test_instance_driven_from_another_thread_than_the_one_that_instantiated_it(host, fmus):
    done = run(host, fmus, "other-thread", 2000)
    done.assert_finished()
    assert (done["reset"], done["identical"], done["thread-kept-state"], done["terminate"]) == (OK, 1, 1, OK)


PYTHON_THREADS = r'''
import sys, threading
import numpy as np
sys.path.insert(0, sys.argv[2])
from fmi_helpers import Instance, OK

def trajectory(tau1):
    arm = Instance(sys.argv[1])
    assert arm.initialize() == OK
    q = []
    for k in range(300):
        assert arm.set_real({"tau[1]": tau1, "tau[2]": -3.0}) == OK
        assert arm.do_step(k * 1e-3, 1e-3) == OK
        q.append(arm.get_real(["q[1]", "q[2]"])[1])
    arm.free()
    return np.array(q)

expected = [trajectory(12.0 + i) for i in range(3)]
results = [None] * 3
threads = [threading.Thread(target=lambda i=i: results.__setitem__(i, trajectory(12.0 + i))) for i in range(3)]
for thread in threads:
    thread.start()
for thread in threads:
    thread.join()
assert all(np.array_equal(got, want) for got, want in zip(results, expected))
print("done")
'''


def test_fmpy_from_python_threads_matches_the_main_thread(fmu_dir, tmp_path):
    # Python threads have thread states: the shim must leave them alone (and not deadlock on
    # the GIL, which fmpy releases during each call).  A guard for the thread-state cache.  (In a
    # process of its own: a deadlock there would stop the test run.)
    done = run_script(PYTHON_THREADS, tmp_path, fmu_dir / "TwoLinkArm.fmu")
    assert done.returncode == 0 and done.stdout.strip() == "done", done.stderr[-3000:]


UNLOAD_WHILE_LOOKING_UP = r'''
import ctypes, sys, threading, time
sys.path.insert(0, sys.argv[2])
from fmi_helpers import Instance, OK

stop = False

def look_up():                 # holds the GIL while it asks the dynamic loader (dlsym)
    libc = ctypes.CDLL(None)
    while not stop:
        getattr(libc, "getpid")
        libc.__dict__.pop("getpid", None)
        time.sleep(0.0002)     # (lets the other threads have the GIL too)

def load_and_unload():         # fmpy frees the instance, then dlcloses the FMU's library
    for _ in range(8):
        arm = Instance(sys.argv[1])
        assert arm.initialize() == OK
        arm.free()

lookers = [threading.Thread(target=look_up) for _ in range(2)]
loaders = [threading.Thread(target=load_and_unload) for _ in range(2)]
for thread in lookers + loaders:
    thread.start()
for thread in loaders:
    thread.join()
stop = True
for thread in lookers:
    thread.join()
print("done")
'''


def test_unloading_an_fmu_while_another_thread_holds_the_gil_and_asks_the_loader(fmu_dir, tmp_path):
    # The shim's destructor runs under the dynamic loader's lock; it freed the pooled instances
    # there, which waits for the GIL, while a Python thread held the GIL and waited for the loader
    # (a ctypes lookup): a deadlock (seen as a hung test run).  Now nothing in it waits for the GIL.
    done = run_script(UNLOAD_WHILE_LOOKING_UP, tmp_path, fmu_dir / "TwoLinkArm.fmu")
    assert done.returncode == 0 and done.stdout.strip() == "done", done.stderr[-3000:]


# ---- the gate (one thread at a time into Python, shared by every FMU of the process) -------------

def run_script(text, tmp_path, fmu, timeout=60):
    """Run the Python script ``text`` with argv ``fmu``, the tests' folder (it imports fmi_helpers)."""
    script = tmp_path / "script.py"
    script.write_text(text)
    return subprocess.run([sys.executable, str(script), str(fmu), str(Path(__file__).resolve().parent)],
                          capture_output=True, text=True, timeout=timeout)


GIL_HOLDER = r'''
import ctypes, sys, threading
sys.path.insert(0, sys.argv[2])
from fmi_helpers import Instance, OK

def trajectory(arm, tau1, steps, call):
    vr_tau, vr_q = (ctypes.c_uint32 * 2)(arm.vr["tau[1]"], arm.vr["tau[2]"]), (ctypes.c_uint32 * 2)(
        arm.vr["q[1]"], arm.vr["q[2]"])
    tau, q, out = (ctypes.c_double * 2)(tau1, -3.0), (ctypes.c_double * 2)(), []
    for k in range(steps):
        assert call("fmi2SetReal", arm.fmu.component, vr_tau, 2, tau) == OK
        assert call("fmi2DoStep", arm.fmu.component, k * 1e-3, 1e-3, 1) == OK
        assert call("fmi2GetReal", arm.fmu.component, vr_q, 2, q) == OK
        out.append(tuple(q))
    return out

def with_gil(library):   # ctypes.PyDLL keeps the GIL during the call, as some Python hosts do
    dll = ctypes.PyDLL(library)
    for name in ("fmi2SetReal", "fmi2GetReal"):
        getattr(dll, name).argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    dll.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    return lambda name, *args: getattr(dll, name)(*args)

def without_gil(arm):    # fmpy's CDLL functions give the GIL back during the call
    return lambda name, *args: int(getattr(arm.fmu, name)(*args) or 0)

arms = [Instance(sys.argv[1], f"arm{i}") for i in range(3)]
for arm in arms:
    assert arm.initialize() == OK
results = [None] * 3
calls = [with_gil(arms[0].fmu.dll._name), without_gil(arms[1]), without_gil(arms[2])]
threads = [threading.Thread(target=lambda i=i: results.__setitem__(i, trajectory(arms[i], 12.0 + i, 400, calls[i])))
           for i in (1, 2)]
for thread in threads:
    thread.start()
results[0] = trajectory(arms[0], 12.0, 400, calls[0])
for thread in threads:
    thread.join()
alone = []
for i in range(3):
    arm = Instance(sys.argv[1], f"alone{i}")
    assert arm.initialize() == OK
    alone.append(trajectory(arm, 12.0 + i, 400, without_gil(arm)))
print("same", int(results == alone))
'''


def test_a_caller_holding_the_gil_does_not_deadlock_at_the_gate(fmu_dir, tmp_path):
    # The main thread calls through ctypes.PyDLL (GIL held) while two Python threads call other
    # instances through fmpy (GIL released, so they pass the gate and then wait for the GIL).
    # Were the GIL holder to wait at the gate, it would wait for a thread that waits for its GIL.
    done = run_script(GIL_HOLDER, tmp_path, fmu_dir / "TwoLinkArm.fmu")
    assert done.returncode == 0 and "same 1" in done.stdout, done.stdout + done.stderr


def test_every_fmu_of_the_process_shares_one_gate(fmu_dir):
    import ctypes

    instances = [Instance(fmu_dir / f"{model}.fmu") for model in ("TwoLinkArm", "ANSFTSMC", "PaperTrajectory")]
    gates = []
    for instance in instances:
        function = instance.fmu.dll.ansftsmc_shim_gate
        function.restype = ctypes.c_void_p
        gates.append(function())
        instance.free()
    get_pointer = ctypes.PYFUNCTYPE(ctypes.c_void_p, ctypes.py_object, ctypes.c_char_p)(
        ("PyCapsule_GetPointer", ctypes.pythonapi))
    shared = get_pointer(getattr(sys, "_ansftsmc_shim_gate_v1"), b"_ansftsmc_shim_gate_v1")
    assert gates[0] is not None and gates == [shared] * 3


FORK_DURING_A_CALL = r"""
import os, sys, threading, time
sys.path.insert(0, sys.argv[2])
from fmi_helpers import Instance, OK

busy, other = Instance(sys.argv[1], "busy"), Instance(sys.argv[1], "other")
assert busy.initialize({"max_internal_step": 1e-5}) == OK and other.initialize() == OK
inside = threading.Event()
def long_step():               # 100,000 RK4 sub-steps: the thread holds the gate for about 0.5 s
    inside.set()
    assert busy.do_step(0.0, 1.0) == OK
thread = threading.Thread(target=long_step)
thread.start()
inside.wait()
time.sleep(0.05)
pid = os.fork()                # the child has no thread in the call, and the gate as it was
if pid == 0:
    os._exit(0 if other.do_step(0.0, 1e-3) == OK else 1)
for _ in range(400):           # 20 s
    done, status = os.waitpid(pid, os.WNOHANG)
    if done:
        break
    time.sleep(0.05)
else:
    os.kill(pid, 9)
    os.waitpid(pid, 0)
    status = None
thread.join()
print("child", "hung" if status is None else os.waitstatus_to_exitcode(status))
"""


def test_a_child_forked_during_another_threads_call_can_call_the_fmus(fmu_dir, tmp_path):
    # multiprocessing's fork start method, with a thread of the parent inside an FMU call
    done = run_script(FORK_DURING_A_CALL, tmp_path, fmu_dir / "TwoLinkArm.fmu")
    assert done.returncode == 0 and "child 0" in done.stdout, done.stdout + done.stderr


BLOCKED_HOLDER = r"""
import sys, threading, time
sys.path.insert(0, sys.argv[2])
from fmi_helpers import Instance, OK

EVENT = threading.Event()          # what the waiting model's step waits for (up to 5 s)
waiting, other = Instance(sys.argv[1], "waiting"), Instance(sys.argv[1], "other")
assert waiting.initialize() == OK and other.initialize() == OK
assert waiting.set_real({"u": 1.0}) == OK
thread = threading.Thread(target=lambda: print("waiting-step", waiting.do_step(0.0, 1e-3)))
thread.start()
time.sleep(0.2)                    # the waiting instance is inside its step, with the GIL released
start = time.perf_counter()
print("other-step", other.do_step(0.0, 1e-3))
print("other-took %.3f" % (time.perf_counter() - start))
EVENT.set()
thread.join()
"""


def test_a_call_blocked_with_the_gil_released_does_not_hold_up_other_fmus(tmp_path):
    # A model whose step waits (with the GIL released) for something the host does after its
    # call on another FMU: without the shim, that call takes the free GIL and runs; a gate that
    # waits for its holder whatever the holder does made it wait until the model gave up (5 s;
    # a deadlock if the model waits for ever).  A sleep, I/O, or a thread the model joins: same.
    from ansftsmc.build import ROOT, build_fmu
    path = build_fmu("Sleepy", tmp_path, module="sleepy_model", class_name="Sleepy",
                     roots=(Path(__file__).resolve().parent / "models", ROOT), log=lambda *_: None)
    done = run_script(BLOCKED_HOLDER, tmp_path, path)
    assert done.returncode == 0 and "other-step 0" in done.stdout and "waiting-step 0" in done.stdout, \
        done.stdout + done.stderr
    took = float(done.stdout.split("other-took ")[1].split()[0])
    assert took < 2.0, done.stdout
