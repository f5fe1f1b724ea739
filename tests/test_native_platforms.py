"""Native FMUs for every platform of fmu_build/native/platforms.py, run where they run: one FMI 2.0 host of
the tests' own (tests/c_host/platform_host.c) built for each platform drives each model's binary (Linux
x86-64 natively, Windows x86-64 under Wine, Linux aarch64 under qemu), the closed paper loop and the closed
UR5 loop (ansftsmc/scenarios/ur5.toml, its FMUs built from the shipped URDF); every platform's run is
compared with the Linux x86-64 run, whose loops are compared with the Python loops (cosim.simulate).  Where the C libraries' pow/exp/tanh/sin/cos differ (measured by
tests/c_host/libm_probe.c on the very arguments the models pass, recorded by libm_record.c), the outputs
may differ: bounded, and only for the models that call a function that differs."""
import functools
import importlib.util
import os
import random
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

import fmu_build
from ansftsmc.build import build_fmu, model_class, model_source
from ansftsmc.paper import load, paper_system, read, scenario_components
from ansftsmc.robots import build_robot, shipped_urdf
from cosim import simulate
from cosim.system import enumeration_value, model_description
from fmu_build import BuildError
from fmu_build.native import platforms as P
from fmu_build.native.compiler import CFLAGS

MODELS = {name: model_class(name) for name in ("PaperTrajectory", "TwoLinkArm", "ANSFTSMC", "CTC")}
#: the closed UR5 loop (ansftsmc/scenarios/ur5.toml): its components' FMUs, built from the shipped URDF
UR5_COMPONENTS = {c: Path(f).stem for c, f in scenario_components("ur5").items()}   # {component: model}
UR5_MODELS = tuple(UR5_COMPONENTS.values())
UR5_SECONDS = read("ur5").data["stop_time"]   # the scenario's whole run
#: the FMU files of the models that are no registry class (the UR5's), filled by the fixture
FMU_FILES = {}
LINUX, WINDOWS, ARM = (P.BY_NAME[n] for n in ("x86_64-linux", "x86_64-windows", "aarch64-linux"))
CROSS = (WINDOWS, ARM)
#: the runs compared with Linux x86-64's: a platform, the host's extra argument.  Windows starts an x64
#: program with the x87 precision control at 53 bits (Microsoft's x64 ABI), Wine at 64 bits: MinGW's
#: sin/cos/exp/pow compute in x87 registers, so both are run.
VARIANTS = {"x86_64-windows": (WINDOWS, ()), "x86_64-windows-x87-53": (WINDOWS, ("53",)), "aarch64-linux": (ARM, ())}
C_HOST = Path(__file__).parent / "c_host"
FMI_HEADERS = Path(importlib.util.find_spec("fmpy").origin).parent / "c-code"
WINE_PREFIX = Path.home() / ".cache" / "ansftsmc-tests" / "wine"   # one prefix for every session
FUNCTIONS = ("pow", "exp", "tanh", "sin", "cos")
LOOP_SECONDS = 10.0


def _no_log(*_):
    pass


# ---- the platform table and the build (quick) ---------------------------------------------------------


def test_one_table_names_every_platform_in_fmi2_and_fmi3():
    assert [p.name for p in P.PLATFORMS] == ["x86_64-linux", "x86_64-windows", "aarch64-linux"]
    assert P.BY_NAME["linux64"] is LINUX and P.BY_NAME["win64"] is WINDOWS
    assert WINDOWS.binary("ANSFTSMC", 2) == "binaries/win64/ANSFTSMC.dll"
    assert WINDOWS.binary("ANSFTSMC", "3.0") == "binaries/x86_64-windows/ANSFTSMC.dll"
    assert ARM.binary("ANSFTSMC", 3) == "binaries/aarch64-linux/ANSFTSMC.so"
    assert P.resolve(None) == [P.host()] == [LINUX]
    assert P.resolve(("linux64", "x86_64-linux", "win64")) == [LINUX, WINDOWS]


def test_an_aarch64_fmi2_binary_is_a_one_line_error_saying_fmi3(tmp_path):
    with pytest.raises(BuildError, match="FMI 3.0") as caught:
        build_fmu("PaperTrajectory", tmp_path, force=True, log=_no_log, native=True, platforms=("aarch64-linux",))
    assert "\n" not in str(caught.value) and not list(tmp_path.glob("*.fmu"))
    with pytest.raises(BuildError, match="unknown platform 'darwin64'"):
        build_fmu("PaperTrajectory", tmp_path, force=True, log=_no_log, native=True, platforms=("darwin64",))


def test_a_missing_cross_compiler_is_a_one_line_error_naming_the_debian_package(tmp_path, monkeypatch):
    monkeypatch.setenv(WINDOWS.variable, str(tmp_path / "no-such-mingw-gcc"))
    with pytest.raises(BuildError) as caught:
        build_fmu("PaperTrajectory", tmp_path, force=True, log=_no_log, native=True, platforms=("linux64", "win64"))
    message = str(caught.value)
    assert "\n" not in message and "gcc-mingw-w64-x86-64" in message and "x86_64-windows" in message


def test_the_entry_point_puts_a_binary_per_platform_and_the_dll_needs_only_windows_dlls(tmp_path):
    path = build_fmu("ANSFTSMC", tmp_path, force=True, log=_no_log, native=True, platforms=("linux64", "win64"))
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
        archive.extractall(tmp_path / "unzipped")
    assert {"binaries/linux64/ANSFTSMC.so", "binaries/win64/ANSFTSMC.dll"} <= names
    dll = tmp_path / "unzipped/binaries/win64/ANSFTSMC.dll"
    assert sorted(P.needed_libraries(WINDOWS, dll)) == ["KERNEL32.dll", "msvcrt.dll"]
    exported = subprocess.run([shutil.which("x86_64-w64-mingw32-objdump"), "-p", str(dll)], capture_output=True,
                              text=True, check=True).stdout.split("[Ordinal/Name Pointer] Table", 1)[1]
    exported = [line.split("]", 1)[1].strip() for line in exported.splitlines() if line.strip().startswith("[")]
    header = (FMI_HEADERS / "fmi2Functions.h").read_text()
    assert exported and all(name.startswith("fmi2") and f"{name}TYPE" in header for name in exported)
    assert "fmi2DoStep" in exported and "native_fail" not in exported   # only the FMI functions


def test_an_fmu_is_up_to_date_only_with_every_binary_asked_for(tmp_path):
    source = model_source("PaperTrajectory")
    build = lambda platforms, force=False: fmu_build.build_fmu(   # noqa: E731
        source, tmp_path, version="test", backend="native", force=force, log=_no_log, platforms=platforms)
    path = build(None, force=True)
    old = path.stat().st_mtime_ns - 10**9
    os.utime(path, ns=(old, old))
    assert build(("linux64",)) == path and path.stat().st_mtime_ns == old   # the same: not built again
    build(("linux64", "win64"))
    assert path.stat().st_mtime_ns != old
    with zipfile.ZipFile(path) as archive:
        assert {"binaries/linux64/PaperTrajectory.so", "binaries/win64/PaperTrajectory.dll"} <= set(archive.namelist())


# ---- running each platform's binaries -----------------------------------------------------------------


def compile_program(target, sources, output, extra=()):
    """A test program for ``target`` (the platform's compiler, the FMUs' floating-point flags)."""
    flags = [f for f in CFLAGS if f not in ("-shared", "-fPIC")]
    output = Path(str(output) + target.program_suffix)
    subprocess.run([target.compiler(), *flags, *extra, f"-I{FMI_HEADERS}", "-o", str(output), *map(str, sources),
                    *target.program_flags, "-lm"], check=True, capture_output=True, text=True)
    return output


def run_program(target, program, *arguments, timeout=300, env=None, options=()):
    """Run ``program`` of ``target`` here (natively, Wine, qemu) on the files ``arguments``, then
    ``options``; its stdout's lines."""
    prefix, runner_env = target.run_command()
    env = {**os.environ, **runner_env, **(env or {})}
    if target is WINDOWS:
        WINE_PREFIX.mkdir(parents=True, exist_ok=True)
        env["WINEPREFIX"] = str(WINE_PREFIX)
    command = [*prefix, target.host_path(program) if not prefix else str(program),
               *(target.host_path(a) for a in arguments), *options]
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env)
    assert result.returncode == 0, f"{target.name}: {result.stdout[-2000:]}{result.stderr[-2000:]}"
    return result.stdout.splitlines()


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def value(text):
    return struct.unpack("<d", struct.pack("<Q", int(text, 16)))[0]


@functools.lru_cache(maxsize=None)
def variables(model):
    """{name: variable} with ``value_reference``, ``base_type`` (an enumeration's "Integer") and ``causality``:
    the registry model's class, else its FMU's model description."""
    if model in MODELS:
        return {v.name: v for v in MODELS[model](instance_name="x").variables}
    return {v.name: Variable(v.valueReference, "Integer" if v.type == "Enumeration" else v.type, v.causality)
            for v in model_description(FMU_FILES[model]).modelVariables}


class Variable:
    def __init__(self, value_reference, base_type, causality):
        self.value_reference, self.base_type, self.causality = value_reference, base_type, causality


class Plan:
    """The calls a platform_host runs; ``fmus`` {model: (library path, guid)}."""

    def __init__(self, fmus):
        self.fmus, self.lines = fmus, []

    def load(self, slot, model):
        library, guid = self.fmus[model]
        self.lines.append(f"load {slot} {library} {guid}")
        self.model = getattr(self, "model", {}) | {slot: model}

    def call(self, *words):
        self.lines.append(" ".join(map(str, words)))

    def set(self, slot, values):
        declared = variables(self.model[slot])
        for kind, base in (("real", "Real"), ("int", "Integer"), ("bool", "Boolean")):
            items = [(declared[name].value_reference, x) for name, x in values.items()
                     if declared[name].base_type == base]
            if items:
                words = [f"{vr} {format(bits(x), '016x') if base == 'Real' else int(x)}" for vr, x in items]
                self.call(kind, slot, len(items), *words)

    def get(self, slot, names):
        declared = variables(self.model[slot])
        self.call("get", slot, len(names), *(declared[n].value_reference for n in names))

    def step(self, slot, t, h):
        self.call("step", slot, format(bits(t), "016x"), format(bits(h), "016x"))

    def copy(self, source, target, pairs):
        a, b = variables(self.model[source]), variables(self.model[target])
        self.call("copy", source, target, len(pairs), *(a[s].value_reference for s, _ in pairs),
                  *(b[t].value_reference for _, t in pairs))

    def write(self, path, replace=None):
        text = "\n".join(self.lines) + "\n"
        for old, new in (replace or {}).items():
            text = text.replace(old, new)
        Path(path).write_text(text)
        return path


def outputs(model):
    return [name for name, v in variables(model).items() if v.causality == "output"]


# the native FMU tests' random drives, each its own instance
DRIVES = [
    ("PaperTrajectory", {}, {}),
    ("TwoLinkArm", {"tau[1]": 40.0, "tau[2]": 20.0, "tau_ext[1]": 1.0, "tau_ext[2]": 1.0}, {}),
    ("TwoLinkArm", {"tau[1]": 10.0, "tau[2]": 10.0}, {"max_internal_step": 3e-4, "m2": 2.0, "q_start[1]": -0.3,
                                                      "disturbance": False}),
    ("ANSFTSMC", {"q[1]": 2.0, "q[2]": 2.0, "dq[1]": 3.0, "dq[2]": 3.0, "q_ref[1]": 2.0, "q_ref[2]": 2.0,
                  "dq_ref[1]": 1.0, "dq_ref[2]": 1.0, "ddq_ref[1]": 1.0, "ddq_ref[2]": 1.0}, {}),
    ("ANSFTSMC", {"q[1]": 2.0, "q[2]": 2.0, "dq[1]": 3.0, "dq[2]": 3.0},
     {"epsilon": 0.3, "k1": 3.0, "tau_max": 20.0, "switching": 2, "limit_torque": True}),
    ("CTC", {"q[1]": 2.0, "q[2]": 2.0, "dq[1]": 3.0, "dq[2]": 3.0, "ddq_ref[1]": 1.0}, {"Kp[1]": 50.0}),
]


def add_drive(plan, k, model, inputs, parameters, steps=300, h=1e-3):
    rng, slot = random.Random(11 + k), f"drive{k}"
    plan.load(slot, model)
    plan.call("setup", slot)
    plan.call("enter", slot)
    plan.set(slot, parameters)
    plan.call("exit", slot)
    plan.get(slot, outputs(model))
    t = 0.0
    for _ in range(steps):
        if inputs:
            plan.set(slot, {name: rng.uniform(-lo, lo) for name, lo in inputs.items()})
        plan.step(slot, t, h if rng.random() < 0.8 else h * rng.choice([0.5, 2.5, 0.1234]))
        plan.get(slot, outputs(model))
        t += h
    plan.call("terminate", slot)
    plan.call("free", slot)


def add_errors(plan):
    """Error paths: values out of range at exitInitializationMode, calls out of order."""
    plan.load("bad", "ANSFTSMC")
    plan.call("step", "bad", format(bits(0.0), "016x"), format(bits(1e-3), "016x"))   # before initialisation
    plan.call("reset", "bad")
    plan.call("setup", "bad")
    plan.call("enter", "bad")
    # out of range (17 digits in the message), outside the recommended range, an enumeration out of range
    plan.set("bad", {"gamma": 1.0000000000000002, "k1": 7.0, "b_hat_start[2]": -1e-300, "switching": 3})
    plan.call("exit", "bad")
    plan.step("bad", 0.0, 1e-3)                                   # in the error state
    plan.get("bad", ["tau[1]"])
    plan.call("reset", "bad")
    plan.call("setup", "bad")
    plan.call("enter", "bad")
    plan.set("bad", {"k1": 0.1 + 0.2})                           # a warning: outside the recommended range
    plan.call("exit", "bad")
    plan.set("bad", {"gamma": 0.5})                              # a fixed parameter in step mode
    plan.call("reset", "bad")
    plan.call("enter", "bad")
    plan.call("exit", "bad")
    plan.step("bad", 0.0, -1.0)                                   # a negative step size
    plan.call("reset", "bad")
    plan.call("enter", "bad")
    plan.call("exit", "bad")
    plan.set("bad", {"tau[1]": 1.0})                              # an output
    plan.set("bad", {"q[1]": float("inf")})                       # a non-finite input
    plan.step("bad", 0.0, 1e-3)
    plan.call("terminate", "bad")
    plan.call("free", "bad")
    plan.load("arm", "TwoLinkArm")
    plan.call("enter", "arm")
    plan.set("arm", {"max_internal_step": 0.0})
    plan.call("exit", "arm")
    plan.call("reset", "arm")
    plan.call("enter", "arm")
    plan.set("arm", {"max_internal_step": 1e-9})
    plan.call("exit", "arm")
    plan.step("arm", 0.0, 1.0)                                    # too many internal steps
    plan.call("free", "arm")


LOOP = {"controller": "ANSFTSMC", "plant": "TwoLinkArm", "reference": "PaperTrajectory"}
ORDER = ("controller", "plant", "reference")   # ansftsmc/scenarios/paper.toml, Gauss-Seidel
INBOUND = {"controller": [("reference", [(f"{v}[{j}]", f"{v}[{j}]") for j in (1, 2)
                                         for v in ("q_ref", "dq_ref", "ddq_ref")]),
                          ("plant", [(f"{v}[{j}]", f"{v}[{j}]") for j in (1, 2) for v in ("q", "dq")])],
           "plant": [("controller", [("tau[1]", "tau[1]"), ("tau[2]", "tau[2]")])], "reference": []}


def add_loop(plan, switching, stop_time=LOOP_SECONDS, h=1e-3):
    """The paper loop as cosim.master runs it (reset, setup, enter, parameters; inputs, exit in order;
    then per step each component's inputs and its step; every output recorded after each step)."""
    slots = {c: f"{c}{switching}" for c in ORDER}
    for c in ORDER:
        plan.load(slots[c], LOOP[c])
    for c in ORDER:
        plan.call("reset", slots[c])
    for c in ORDER:
        plan.call("setup", slots[c])
        plan.call("enter", slots[c])
        if c == "controller":
            plan.set(slots[c], {"switching": switching})
    for c in ORDER:
        for source, pairs in INBOUND[c]:
            plan.copy(slots[source], slots[c], pairs)
        plan.call("exit", slots[c])
    record = lambda: [plan.get(slots[c], outputs(LOOP[c])) for c in ORDER]   # noqa: E731
    record()
    n_steps = int(np.ceil(stop_time / h - 1e-9))
    for k in range(n_steps):
        t = 0.0 + k * h
        step = min(h, stop_time - t) if k == n_steps - 1 else h
        for c in ORDER:
            for source, pairs in INBOUND[c]:
                plan.copy(slots[source], slots[c], pairs)
            plan.step(slots[c], t, step)
        record()
    for c in ORDER:
        plan.call("terminate", slots[c])


def inbound_of(system):
    """{component: [(source, [(output, input)])]}: its inputs grouped per source as cosim.master groups them
    (in the order the connections first name the pair)."""
    inbound = {c: {} for c in system.step_order()}
    for source, target in system.connections:
        (sc, sv), (tc, tv) = source.split(".", 1), target.split(".", 1)
        inbound[tc].setdefault(sc, []).append((sv, tv))
    return {c: list(groups.items()) for c, groups in inbound.items()}


def add_system_loop(plan, prefix, system, stop_time, h):
    """A scenario's loop (a cosim System: its FMUs, order, parameters and connections) as cosim.master runs
    it, as :func:`add_loop`; the slots are ``prefix`` + component."""
    order, inbound = system.step_order(), inbound_of(system)
    model = {c: Path(system.components[c]).stem for c in order}
    slots = {c: f"{prefix}{c}" for c in order}
    for c in order:
        plan.load(slots[c], model[c])
    for c in order:
        plan.call("reset", slots[c])
    for c in order:
        plan.call("setup", slots[c])
        plan.call("enter", slots[c])
        described = {v.name: v for v in model_description(system.components[c]).modelVariables}
        plan.set(slots[c], {name: enumeration_value(described[name], x) if described[name].type == "Enumeration"
                            else x for name, x in system.parameters.get(c, {}).items()})
    copy = lambda c: [plan.copy(slots[s], slots[c], pairs) for s, pairs in inbound[c]]   # noqa: E731
    for c in order:
        copy(c)
        plan.call("exit", slots[c])
    record = lambda: [plan.get(slots[c], outputs(model[c])) for c in order]   # noqa: E731
    record()
    n_steps = int(np.ceil(stop_time / h - 1e-9))
    for k in range(n_steps):
        t = 0.0 + k * h
        step = min(h, stop_time - t) if k == n_steps - 1 else h
        for c in order:
            copy(c)
            plan.step(slots[c], t, step)
        record()
    for c in order:
        plan.call("terminate", slots[c])


def ur5_scenario(fmu_dir):
    return load("ur5", fmu_dir=fmu_dir)


def the_plan(fmus, fmu_dir, ur5=True):
    """Every drive, the error paths, the paper loop with either switching, then (``ur5``) the UR5 loop."""
    plan = Plan(fmus)
    for k, (model, inputs, parameters) in enumerate(DRIVES):
        add_drive(plan, k, model, inputs, parameters)
    add_errors(plan)
    for switching in (1, 2):
        add_loop(plan, switching)
    if ur5:
        scenario = ur5_scenario(fmu_dir)
        assert scenario.master == "gauss-seidel"
        add_system_loop(plan, "ur5", scenario.system, UR5_SECONDS, scenario.step_size)
    return plan


def sources_of(fmu, directory):
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(directory)
    xml = (directory / "modelDescription.xml").read_text()
    guid = xml.split('guid="', 1)[1].split('"', 1)[0]
    files = [directory / "sources" / n.split('"', 1)[0] for n in xml.split('<File name="')[1:]]
    return guid, files


@pytest.fixture(scope="module")
def platform_runs(tmp_path_factory):
    """{platform name: the host's lines}, {"record": the recording run}, and the FMU folder."""
    for target in CROSS:   # a missing runner fails here, naming its package
        target.run_command()
    root = tmp_path_factory.mktemp("platforms")
    fmu_dir = root / "fmus"
    libraries = {p.name: {} for p in (*P.PLATFORMS, )} | {"record": {}}
    built = {model: build_fmu(model, fmu_dir, force=True, log=_no_log, native=True, platforms=("linux64", "win64"))
             for model in MODELS}
    suffixes = tuple(model.rsplit("_", 1)[1] for model in UR5_MODELS)
    robot = build_robot(shipped_urdf("ur5"), fmu_dir, name="UR5", force=True, log=_no_log, self_contained=False,
                        native=True, suffixes=suffixes, platforms=("linux64", "win64"))
    assert sorted(robot) == sorted(UR5_MODELS)
    FMU_FILES.update(robot)
    for model, path in (built | robot).items():
        unzipped = root / model
        guid, files = sources_of(path, unzipped)
        libraries[LINUX.name][model] = (unzipped / LINUX.binary(model, 2), guid)
        libraries[WINDOWS.name][model] = (unzipped / WINDOWS.binary(model, 2), guid)
        # aarch64: the same sources and flags into an aarch64 .so (its FMU is FMI 3.0's)
        arm = P.build_library(ARM, files, root / f"{model}-aarch64.so", [unzipped / "sources"])
        libraries[ARM.name][model] = (arm, guid)
        # Linux x86-64 recording every libm argument
        record = P.build_library(LINUX, [*files, C_HOST / "libm_record.c"], root / f"{model}-record.so",
                                 [unzipped / "sources"], (f'-DRECORD_NAME="{model}"', "-Wl,-Bsymbolic", "-ldl"))
        libraries["record"][model] = (record, guid)
    plan = the_plan({m: (f"@{m}@", guid) for m, (_, guid) in libraries[LINUX.name].items()}, fmu_dir)
    runs, probes, hosts = {}, {}, {}
    for target in P.PLATFORMS:
        host = compile_program(target, [C_HOST / "platform_host.c"], root / f"host-{target.name}")
        probes[target.name] = compile_program(target, [C_HOST / "libm_probe.c"], root / f"probe-{target.name}")
        paths = {f"@{m}@": target.host_path(lib) for m, (lib, _) in libraries[target.name].items()}
        plan_file = plan.write(root / f"plan-{target.name}.txt", paths)
        hosts[target.name] = host
        for variant, (chosen, options) in VARIANTS.items():
            if chosen is target:
                runs[variant] = run_program(target, host, plan_file, options=options)
        if target is LINUX:
            runs[target.name] = run_program(target, host, plan_file)
        if target is LINUX:
            records = root / "records"
            records.mkdir()
            paths = {f"@{m}@": str(lib) for m, (lib, _) in libraries["record"].items()}
            runs["record"] = run_program(LINUX, host, plan.write(root / "plan-record.txt", paths),
                                         env={"LIBM_RECORD_DIR": str(records)})
    return {"runs": runs, "probes": probes, "hosts": hosts, "root": root, "fmu_dir": fmu_dir,
            "libraries": libraries}


def parsed(lines):
    """(the lines but values: statuses, messages, call order) and {slot: [[values] per get]}."""
    calls, values = [], {}
    for line in lines:
        words = line.split()
        if words[0] == "get":
            calls.append(" ".join(words[:3]))
            values.setdefault(words[1], []).append([value(w) for w in words[3:]])
        elif words[0] != "x87":
            calls.append(line)
    return calls, values


@pytest.mark.slow
def test_the_linux64_host_runs_the_closed_loop_as_the_python_loop_to_the_bit(platform_runs):
    """The C host's loop on the linux64 binaries = cosim.simulate on the same FMUs: the reference."""
    _, values = parsed(platform_runs["runs"][LINUX.name])
    for switching in (1, 2):
        system = paper_system(platform_runs["fmu_dir"], parameters={"controller": {"switching": switching}})
        python = simulate(system, stop_time=LOOP_SECONDS, step_size=1e-3)
        assert len(python) == int(LOOP_SECONDS * 1000) + 1
        for c in ORDER:
            host = np.array(values[f"{c}{switching}"])
            assert host.shape[0] == len(python)
            for j, name in enumerate(outputs(LOOP[c])):
                assert np.array_equal(python[f"{c}.{name}"].view(np.uint64), host[:, j].view(np.uint64)), (c, name)


@pytest.mark.slow
def test_the_linux64_host_runs_the_closed_ur5_loop_as_the_python_loop_to_the_bit(platform_runs):
    """The UR5 scenario (ansftsmc/scenarios/ur5.toml) in the C host on the linux64 binaries = cosim.simulate
    of the scenario on the same FMUs, every output of every component (over UR5_SECONDS)."""
    _, values = parsed(platform_runs["runs"][LINUX.name])
    scenario = ur5_scenario(platform_runs["fmu_dir"])
    python = simulate(scenario.system, stop_time=UR5_SECONDS, step_size=scenario.step_size, master=scenario.master)
    assert len(python) == round(UR5_SECONDS / scenario.step_size) + 1
    assert len(python.dtype.names) == 1 + sum(len(outputs(m)) for m in UR5_MODELS)   # time and every output
    for c, model in UR5_COMPONENTS.items():
        host = np.array(values[f"ur5{c}"])
        assert host.shape == (len(python), len(outputs(model)))
        for j, name in enumerate(outputs(model)):
            assert np.array_equal(python[f"{c}.{name}"].view(np.uint64), host[:, j].view(np.uint64)), (c, name)


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_every_call_status_and_message_is_the_same_on_each_platform(platform_runs, variant):
    linux, other = (parsed(platform_runs["runs"][p])[0] for p in (LINUX.name, variant))
    assert other == linux
    messages = "\n".join(line for line in linux if line.startswith("log "))
    assert "gamma = 1.0000000000000002 is out of range; it must lie in (0.0, 1.0)" in messages
    assert "b_hat_start[2] = -1e-300 is out" in messages and "k1 = 0.30000000000000004 is outside" in messages
    assert "cannot set tau[1] in the step mode state: outputs cannot be set" in messages
    assert "exit bad 3" in linux and "step bad 3" in linux and "exit arm 3" in linux   # fmi2Error


@pytest.fixture(scope="module")
def libm_agreement(platform_runs):
    """{platform: {model: {function: (arguments, how many differ, max ULP, max difference in ULPs of
    max(1, |f|))}}}: the platform's C library against glibc x86-64 on the arguments the models passed."""
    root, records = platform_runs["root"], platform_runs["root"] / "records"
    table = {variant: {} for variant in VARIANTS}
    arguments = {m: np.unique(np.fromfile(records / f"{m}.bin", dtype=np.uint64).reshape(-1, 3), axis=0)
                 for m in (*MODELS, *UR5_MODELS)}
    np.concatenate(list(arguments.values())).tofile(root / "libm-args.bin")   # one run per platform: one Wine start
    results = {}
    for variant, (target, options) in {LINUX.name: (LINUX, ()), **VARIANTS}.items():
        out = root / f"libm-{variant}.bin"
        run_program(target, platform_runs["probes"][target.name], root / "libm-args.bin", out, options=options)
        results[variant] = np.fromfile(out, dtype=np.uint64).view(np.int64)
    start = 0
    for model, data in arguments.items():
        part = slice(start, start + len(data))
        start += len(data)
        for variant in VARIANTS:
            entry = {}
            for code, function in enumerate(FUNCTIONS):
                chosen = data[:, 0] == code
                if chosen.any():
                    a, b = results[LINUX.name][part][chosen], results[variant][part][chosen]
                    entry[function] = (int(chosen.sum()), int(np.count_nonzero(a != b)), max_ulp(a, b),
                                       max_scaled(a, b))
            table[variant][model] = entry
    return table


@pytest.mark.slow
def test_the_c_libraries_agree_where_measured(libm_agreement):
    """The measurement (printed for docs/platforms.md): aarch64 glibc is x86-64 glibc's code, to the bit;
    MinGW's x87 sin/cos/exp/pow and msvcrt's tanh differ by a few units of 2**-52 of max(1, |f|)."""
    for target, models in libm_agreement.items():
        for model, entry in models.items():
            print(target, model, {f: f"{n} arguments, {d} differ, max {u} ULP, max {s:.3g} ULP of max(1, |f|)"
                                  for f, (n, d, u, s) in entry.items()})
    assert all(d == 0 for entry in libm_agreement[ARM.name].values() for _, d, _, _ in entry.values())
    for variant in ("x86_64-windows", "x86_64-windows-x87-53"):
        assert all(s <= 2 for entry in libm_agreement[variant].values() for _, _, _, s in entry.values())
    assert any(d for entry in libm_agreement["x86_64-windows"].values() for _, d, _, _ in entry.values())


def max_ulp(a, b):
    """The largest distance in units in the last place between the doubles of bits a and b (int64):
    their ordered integers' difference (NaN = NaN)."""
    nan = lambda x: (x & 0x7FF0000000000000 == 0x7FF0000000000000) & (x & 0x000FFFFFFFFFFFFF != 0)  # noqa: E731
    both = nan(a) & nan(b)
    order = lambda x: np.where(x < 0, np.int64(-2**63) - x, x)   # noqa: E731
    distance = np.abs(order(a[~both]).astype(object) - order(b[~both]).astype(object))
    return int(distance.max()) if distance.size else 0


def max_scaled(a, b):
    """The largest |a - b| / max(1, |a|) in units of 2**-52 (where sin is near 0, say, a ULP is tiny)."""
    a, b = a.view(np.float64), b.view(np.float64)
    both = np.isnan(a) & np.isnan(b)
    a, b = a[~both], b[~both]
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(a))) / 2.0**-52) if a.size else 0.0


SLOT_MODELS = {"bad": ["ANSFTSMC"], "arm": ["TwoLinkArm"]} | {f"{c}{s}": list(LOOP.values()) for c in ORDER
                                                             for s in (1, 2)} \
    | {f"ur5{c}": list(UR5_MODELS) for c in UR5_COMPONENTS}   # a closed loop's outputs depend on every model


def models_of(slot):
    return [DRIVES[int(slot[5:])][0]] if slot.startswith("drive") else SLOT_MODELS[slot]


def differs(libm_agreement, variant, models):
    return any(d for m in models for _, d, _, _ in libm_agreement[variant][m].values())


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_each_platform_gives_the_linux64_bits_where_its_c_library_agrees(platform_runs, libm_agreement, variant):
    _, linux = parsed(platform_runs["runs"][LINUX.name])
    _, other = parsed(platform_runs["runs"][variant])
    assert other.keys() == linux.keys()
    for slot in linux:
        a, b = np.array(linux[slot]), np.array(other[slot])
        if not differs(libm_agreement, variant, models_of(slot)):
            assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), (variant, slot)
            continue
        # a function differs in its last bit: the results differ, bounded (relative to the signal's size)
        scale = np.maximum(np.max(np.abs(a), axis=0), 1.0)
        assert np.all(np.isfinite(b)) and np.max(np.abs(a - b) / scale) < 1e-12, (variant, slot)
        print(variant, slot, "max |difference| / max(1, max |output|):", np.max(np.abs(a - b) / scale))


def rebuilt_by_fmpy(fmu, directory, compiler=None):
    """The FMU unzipped into ``directory`` without its binaries, its binary built again by fmpy (CMake,
    fmpy's flags: Release -O3, no -ffp-contract, no -fno-builtin) from its sources; the library's path.
    fmpy's CMakeLists links no libm: the math library is named (docs/platforms.md says so)."""
    from fmpy.build import build_platform_binary

    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(directory)
    shutil.rmtree(directory / "binaries")
    options = {"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"} | ({"CMAKE_C_COMPILER:FILEPATH": compiler} if compiler else {})
    build_dir = directory.parent / f"{directory.name}-cmake"
    build_dir.mkdir()
    build_platform_binary(str(directory.resolve()), build_dir=str(build_dir), cmake_options=options)
    return directory / LINUX.binary(fmu.stem, 2)   # fmpy installs into this machine's folder


@pytest.mark.slow
def test_fmpy_rebuilds_each_binary_from_the_fmus_sources_to_the_same_bits(platform_runs):
    """The FMU's sources build with fmpy's own CMake flags: the same results to the bit on x86-64; on
    aarch64 too, where gcc -O3 would fuse a*b+c into FMAs but for the sources' FP_CONTRACT pragma.  The
    paper models' (not the UR5's: the plan without its loop, the Linux run's lines up to it)."""
    root, runs = platform_runs["root"], platform_runs["runs"]
    plan = the_plan({m: (f"@{m}@", platform_runs["libraries"][LINUX.name][m][1]) for m in MODELS},
                    platform_runs["fmu_dir"], ur5=False)
    for target in (LINUX, ARM):
        paths = {}
        for model in MODELS:
            library = rebuilt_by_fmpy(platform_runs["fmu_dir"] / f"{model}.fmu", root / f"fmpy-{target.name}-{model}",
                                      None if target is LINUX else target.compiler())
            assert library.is_file()
            paths[f"@{model}@"] = target.host_path(library)
        lines = run_program(target, platform_runs["hosts"][target.name],
                            plan.write(root / f"plan-fmpy-{target.name}.txt", paths))
        linux = [x for x in runs[LINUX.name] if not x.startswith("x87")]
        lines = [x for x in lines if not x.startswith("x87")]
        assert lines == linux[:len(lines)] and linux[len(lines)].startswith("load ur5"), target.name
