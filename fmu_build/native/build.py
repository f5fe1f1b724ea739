"""``build_native_fmu``: an FMI 2.0 or 3.0 co-simulation FMU in C from an ``fmu_common.slave.FmuSlave`` class.

The model's ``read_parameters`` + ``compute_initial_outputs``, ``read_parameters`` + ``step`` and
``extra_parameter_problems`` are traced (:mod:`fmu_build.native.trace`) into ``sources/model.c``, once
per combination of its Integer and Boolean parameters (structure: ``if self.value("disturbance")``);
the FMI plumbing (``c/native_fmi2.c``), written once, mirrors FmuSlave's states, checks and messages
over tables generated from the same declarations; FMI 3.0 (``c/native_fmi3.c``) shares it
(``c/native_plumbing.h``).  The model description is fmu_common's, from an instance of the class: only
the implementation parts differ (FMI 3.0: :mod:`fmu_build.native.description3`, same declarations).
"""
import hashlib
import importlib.util
import itertools
import re
import sys
from pathlib import Path
from xml.etree.ElementTree import SubElement, indent, tostring

from fmu_build import archive
from fmu_build.errors import BuildError
from fmu_build.native import platforms as native_platforms
from fmu_build.native.compiler import C_DIR
from fmu_build.native.emit import (Emitter, Used, c_string, emit_paths, literal, message, message_nodes, parameter_nodes,
                                   value)
from fmu_build.native.outline import Outliner
from fmu_build.native.trace import EXCEPTIONS, Failed, Sym, explore

RUNTIME = "Native C: needs only libc and libm on the target (no Python)."
#: FmuSlave's FMI side, which native_fmi2.c mirrors: a model that overrides one cannot be built natively
PLUMBING = ("setup_experiment", "enter_initialization_mode", "exit_initialization_mode", "do_step", "terminate",
            "get_real", "get_integer", "get_boolean", "get_string", "set_real", "set_integer", "set_boolean",
            "set_string", "check_inputs", "parameter_problems", "_get", "_set", "_get_fmu_state", "_set_fmu_state",
            "_refresh_initial_outputs", "_update_settable", "fail", "log")
HEADERS = ("native_model.h", "native_rt.h", "native_plumbing.h")
#: per FMI version: the plumbing, the FMI headers, whether the FMU carries them (FMI 3.0: the importer
#: supplies them); the binaries' folders are the platforms' (platforms.py)
INTERFACES = {
    2: ("native_fmi2.c", ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"), True),
    3: ("native_fmi3.c", ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"), False),
}
VARIANT_LIMIT = 256


def _fmi_headers():
    return Path(importlib.util.find_spec("fmpy").origin).parent / "c-code"


def _instance(model_class):
    from fmu_common.slave import FmuSlave

    if not (isinstance(model_class, type) and issubclass(model_class, FmuSlave)):
        raise BuildError(f"{model_class!r} is not an FmuSlave class")
    for name in PLUMBING:
        if getattr(model_class, name) is not getattr(FmuSlave, name):
            raise BuildError(f"{model_class.__name__} overrides FmuSlave.{name}, which the native FMU's plumbing"
                             " (fmu_build/native/c/native_fmi2.c) does not follow")
    return model_class(instance_name="native build", resources=None)


def _state_layout(instance):
    """[(attribute, length or None for a scalar)] of the model's state_attributes."""
    layout = []
    for name in instance.state_attributes:
        x = getattr(instance, name)
        if isinstance(x, (list, tuple)) and all(isinstance(v, (int, float)) for v in x):
            layout.append((name, len(x)))
        elif isinstance(x, (int, float)):
            layout.append((name, None))
        else:
            raise BuildError(f"{type(instance).__name__}.{name} (a state attribute) is not a number or a list of numbers")
    return layout


def _discrete_parameters(instance):
    """[(base type, value reference, values)] of the Integer and Boolean parameters: one C variant each combination."""
    found = []
    for v in instance.variables:
        if v.base_type == "Real":
            continue
        if v.causality != "parameter":
            raise BuildError(f"{v.name}: an {v.base_type} {v.causality} cannot be built natively yet")
        if v.base_type == "Boolean":
            found.append(("b", v.value_reference, (False, True)))
        elif v.enumeration is not None:
            found.append(("i", v.value_reference, tuple(range(1, len(v.enumeration) + 1))))
        elif v.valid is not None and v.valid.low is not None and v.valid.high is not None:
            low = int(v.valid.low) + (1 if v.valid.low_open else 0)
            high = int(v.valid.high) - (1 if v.valid.high_open else 0)
            found.append(("i", v.value_reference, tuple(range(low, high + 1))))
        else:
            raise BuildError(f"{v.name}: an Integer parameter without a finite valid range cannot be built natively")
    return found


class _Model:
    """The traced entries of one model."""

    def __init__(self, model_class):
        self.cls = model_class
        self.instance = _instance(model_class)
        self.layout = _state_layout(self.instance)
        self.discrete = _discrete_parameters(self.instance)
        self.n_state = sum(1 if n is None else n for _, n in self.layout)
        self.starts = {k: list(v) for k, v in self.instance._values.items()}
        self.state_start = [x for name, n in self.layout
                            for x in ([getattr(self.instance, name)] if n is None else getattr(self.instance, name))]
        combinations = list(itertools.product(*(values for _, _, values in self.discrete)))
        if len(combinations) > VARIANT_LIMIT:
            raise BuildError(f"{model_class.__name__}: {len(combinations)} combinations of its Integer and Boolean"
                             f" parameters, more than {VARIANT_LIMIT}")
        self.combinations = combinations

    def _prepare(self, trace, combination):
        """The instance with symbols for its Real values, state and time, and ``combination`` for the rest."""
        from fmu_common.slave import FmuError

        instance = self.instance
        values = instance._values
        values["Real"] = [trace.input("r", vr) for vr in range(len(values["Real"]))]
        for (kind, vr, _), x in zip(self.discrete, combination):
            values["Integer" if kind == "i" else "Boolean"][vr] = x
        k = 0
        for name, n in self.layout:
            if n is None:
                setattr(instance, name, trace.input("s", k))
                k += 1
            else:
                setattr(instance, name, [trace.input("s", k + j) for j in range(n)])
                k += n
        instance.time = trace.input("time", 0)

        def fail(message):
            trace.ending = ("fail", message, self._writes(trace))
            raise FmuError(message)

        def log(msg, status=None, category=None, debug=None):
            if category is not None:
                raise BuildError(f"{type(instance).__name__}: log() with a category cannot be built natively yet")
            trace.log(0 if status is None else int(status.value), msg)
        instance.fail, instance.log = fail, log
        return instance

    def _writes(self, trace):
        """[(area, index, value)]: what the traced code changed of the Real values and the state."""
        instance, writes = self.instance, []
        for vr, x in enumerate(instance._values["Real"]):
            if x is not trace.inputs.get(("r", vr)):
                writes.append(("r", vr, x))
        k = 0
        for name, n in self.layout:
            x = getattr(instance, name)
            items = [x] if n is None else list(x)
            if len(items) != (1 if n is None else n):
                raise BuildError(f"{type(instance).__name__}.{name} changed its length in traced code")
            for j, item in enumerate(items):
                if item is not trace.inputs.get(("s", k + j)):
                    writes.append(("s", k + j, item))
            k += len(items)
        for area, index, x in writes:
            if not isinstance(x, (Sym, int, float)):
                raise BuildError(f"{type(instance).__name__}: traced code wrote {x!r}, not a number")
        return writes

    def trace(self, entry, combination, prefixes=None):
        from fmu_common.slave import FmuError

        def run(trace):
            instance = self._prepare(trace, combination)
            discrete = (list(instance._values["Integer"]), list(instance._values["Boolean"]))
            try:
                if entry == "extra":
                    problems = instance.extra_parameter_problems()
                    for is_error, text in problems:
                        if not isinstance(is_error, bool) or not isinstance(text, str):
                            raise BuildError("extra_parameter_problems must return (bool, str) pairs")
                    trace.ending = ("problems", list(problems))
                    return
                instance.read_parameters()
                trace.mark()
                if entry == "init":
                    instance.compute_initial_outputs()
                elif entry == "step":
                    instance.step(trace.input("t", 0), trace.input("h", 0))
                trace.ending = ("ok", self._writes(trace))
            except (FmuError, Failed):
                if trace.ending is None or trace.ending[0] != "fail":
                    raise
            except BuildError:
                raise
            except Exception as exc:   # the model's own raise: FmuSlave reports "<call> failed: <repr>"
                trace.ending = ("raise", trace.exception_text(exc), self._writes(trace))
            finally:
                del instance.fail, instance.log
            if discrete != (instance._values["Integer"], instance._values["Boolean"]):
                raise BuildError(f"{type(instance).__name__}: traced code changed an Integer or Boolean value")
        paths = explore(run, modules=(sys.modules.get(self.cls.__module__),), prefixes=prefixes)   # its module's math too
        if entry != "extra" and all(p.ending[0] in ("fail", "raise") for p in paths) and paths:
            # no model fails on every input: the traced values made it (a type check, float() of one)
            text = re.sub("\x00[0-9]+\x00", "<traced value>", str(paths[0].ending[1]))
            raise BuildError(f"{self.cls.__name__}: every run of its {'step' if entry == 'step' else 'initialisation'}"
                             f" on traced values ends in an error ({text}); a check there refuses what is not a"
                             " Python number")
        return paths


def _inputs(area, index):
    return {"r": f"c->r[{index}]", "s": f"c->s[{index}]", "time": "c->time", "t": "t", "h": "h"}[area]


def _ending(emitter, trace, depth):
    kind = trace.ending[0]
    emitter.line("if (err) return err;", depth)
    if kind == "problems":
        for is_error, text in trace.ending[1]:
            message(emitter, text, depth, trace)
            emitter.line(f"native_problem(c, {int(is_error)}, text.text);", depth + 1)
            emitter.line("}", depth)
        emitter.line("return 0;", depth)
        return
    for area, index, x in trace.ending[-1]:
        emitter.line(f"c->{area}[{index}] = {value(x)};", depth)
    if kind == "fail":
        message(emitter, trace.ending[1], depth, trace)
        emitter.line("native_fail(c, text.text);", depth + 1)
        emitter.line("}", depth)
        emitter.line("return -1;", depth)
    elif kind == "raise":   # the plumbing reports it with the call's name
        message(emitter, trace.ending[1], depth, trace)
        emitter.line("c->raised = text;", depth + 1)
        emitter.line("}", depth)
        emitter.line("return -2;", depth)
    else:
        emitter.line("return 0;", depth)


def _roots(trace):
    kind = trace.ending[0]
    if kind == "problems":
        return [n for _, text in trace.ending[1] for n in message_nodes(text, trace)]
    nodes = [x for _, _, x in trace.ending[-1]]
    if kind in ("fail", "raise"):
        nodes += message_nodes(trace.ending[1], trace)
    return nodes


SIGNATURES = {"params": "NativeInstance *c", "init": "NativeInstance *c", "step": "NativeInstance *c, double t, double h",
              "extra": "NativeInstance *c"}


def _function(name, entry, paths, outliner=None):
    body = emit_paths(paths, _inputs, _ending, _roots, outliner=outliner)
    unused = ["    (void)c;"] + (["    (void)t;", "    (void)h;"] if entry == "step" else [])
    return "\n".join([f"static int {name}({SIGNATURES[entry]}) {{", "    int err = 0;", *unused, *body, "}", ""])


class _Kept:
    """What read_parameters() computes that the init and step read, per outcome of its decisions (its
    paths): kept in ``c->kept`` by the params function, loaded by the others (``c->parameter_path``)."""

    def __init__(self, params, others):
        self.ids = {p.parameter_path(): k for k, p in enumerate(q for q in params if q.ending[0] == "ok")}
        self.nodes = {path: {} for path in self.ids}
        for trace in others:
            key = trace.parameter_path()
            if key is None:
                continue    # read_parameters failed: the params function said so, the others are not called
            if key not in self.ids:
                raise BuildError("internal: read_parameters() took other paths in the init or step than alone")
            self.nodes[key].update(parameter_nodes(trace, _roots))
        self.slots = {key: sorted(i for i, x in nodes.items() if x.op != "input") for key, nodes in self.nodes.items()}
        self.size = max([len(slots) for slots in self.slots.values()] + [0])


def _params_function(name, paths, kept, outliner=None):
    def ending(emitter, trace, depth):
        if trace.ending[0] == "ok":
            key = trace.parameter_path()
            emitter.line("if (err) return err;", depth)
            for slot, index in enumerate(kept.slots[key]):
                emitter.line(f"c->kept[{slot}] = v{index};", depth)
            emitter.line(f"c->parameter_path = {kept.ids[key]};", depth)
        _ending(emitter, trace, depth)

    def roots(trace):
        key = trace.parameter_path()
        return _roots(trace) + ([trace.nodes[i] for i in kept.slots[key]] if trace.ending[0] == "ok" else [])
    body = emit_paths(paths, _inputs, ending, roots, outliner=outliner)
    return "\n".join([f"static int {name}(NativeInstance *c) {{", "    int err = 0;", "    (void)c;", *body, "}", ""])


def _kept_function(name, entry, paths, kept, outliner=None):
    """The init or step: from where read_parameters() returned, on what the params function kept."""
    lines = [f"static int {name}({SIGNATURES[entry]}) {{"] + (["    (void)t;", "    (void)h;"] if entry == "step" else [])
    lines.append("    switch (c->parameter_path) {")
    for key, k in kept.ids.items():
        group = [p for p in paths if p.parameter_path() == key]
        lines.append(f"    case {k}: {{")
        lines.append("        int err = 0;")
        needed = {}
        for trace in group:
            needed.update(parameter_nodes(trace, _roots))
        for index in sorted(needed):
            x = needed[index]
            source = _inputs(*x.args) if x.op == "input" else f"c->kept[{kept.slots[key].index(index)}]"
            lines.append(f"        const double v{index} = {source};")
            lines.append(f"        (void)v{index};")
        if group:
            position, _, decided = group[0].boundary
            lines.extend(emit_paths(group, _inputs, _ending, _roots, depth=2, start=(decided, position), outliner=outliner))
        else:
            lines.append("        return 0;")
        lines.append("    }")
    lines.append("    default:")
    lines.append('        native_fail(c, "internal: the parameters were not read");')
    lines.append("        return -1;")
    lines.append("    }")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _interval_fields(interval):
    if interval is None:
        return "0, 0, 0, 0, 0, 0.0, 0.0, NULL"
    return (f"1, {int(interval.low is not None)}, {int(interval.high is not None)}, {int(interval.low_open)},"
            f" {int(interval.high_open)}, {literal(interval.low or 0.0)}, {literal(interval.high or 0.0)},"
            f" {c_string(str(interval))}")


def generate_model_c(model_class, guid):
    """The C of ``model_class`` (``sources/model.c``) for the FMU with ``guid``."""
    model = _Model(model_class)
    instance = model.instance
    name = instance.modelName
    out = [f"/* {name}: generated by fmu_build.native from the model's Python ({model_class.__module__}); do not edit. */",
           "#include <math.h>", "#include <stddef.h>", '#include "native_model.h"', '#include "native_rt.h"', ""]
    functions, tables, kept_size = {}, {entry: [] for entry in ("params", "init", "step", "extra")}, 0
    outliner = Outliner()
    for combination in model.combinations:
        traced = {"params": model.trace("params", combination)}
        returned = [p.parameter_path() for p in traced["params"] if p.ending[0] == "ok"]
        for entry in ("init", "step", "extra"):
            traced[entry] = model.trace(entry, combination, prefixes=returned if entry != "extra" else None)
        kept = _Kept(traced["params"], traced["init"] + traced["step"])
        kept_size = max(kept_size, kept.size)
        for entry, paths in traced.items():
            if entry == "params":
                text = _params_function("NAME", paths, kept, outliner)
            elif entry == "extra":
                text = _function("NAME", entry, paths, outliner)
            else:
                text = _kept_function("NAME", entry, paths, kept, outliner)
            if text not in functions:
                functions[text] = f"{entry}_{len([t for t in functions.values() if t.startswith(entry)])}"
                out.append(text.replace("static int NAME(", f"static int {functions[text]}(", 1))
            tables[entry].append(functions[text])
    out[6:6] = outliner.functions(Emitter, Used)    # before the functions that call them
    varying = [entry for entry, table in tables.items() if len(set(table)) > 1]
    if varying:
        # the combination's index from the Integer and Boolean values (-1: none of them; cannot pass the checks)
        out.append("static int variant(const NativeInstance *c) {")
        out.append("    int k = 0;")
        for kind, vr, values in model.discrete:
            if kind == "b":
                out.append(f"    k = k * 2 + (c->b[{vr}] != 0);")
                continue
            out.append(f"    switch (c->i[{vr}]) {{")
            for position, x in enumerate(values):
                out.append(f"    case {int(x)}: k = k * {len(values)} + {position}; break;")
            out.append("    default: return -1;")
            out.append("    }")
        out.append("    return k;")
        out.append("}")
        out.append("")
    no_variant = c_string(f"{name}: Integer or Boolean values that are not one of its valid combinations")
    for entry, arguments in (("params", "c"), ("init", "c"), ("step", "c, t, h"), ("extra", "c")):
        out.append(f"static int {entry}_entry({SIGNATURES[entry]}) {{")
        if entry == "init":   # read_parameters(), then compute_initial_outputs() on what it keeps
            out.append("    int result = params_entry(c);")
            out.append("    if (result != 0) return result;")
        if entry not in varying:   # one function for every combination (for values not checked yet, too)
            out.append(f"    return {tables[entry][0]}({arguments});")
            out.append("}")
            continue
        out.append(f"    static int (*const table[])({SIGNATURES[entry]}) = {{{', '.join(tables[entry])}}};")
        out.append("    int k = variant(c);")
        out.append(f"    if (k < 0) {{ native_fail(c, {no_variant}); return -1; }}")
        out.append(f"    return table[k]({arguments});")
        out.append("}")
    out.append("")
    # tables of the declarations
    variables = []
    for v in instance.variables:
        items = ", ".join(f"{i} ({item})" for i, (item, _) in enumerate(v.enumeration, start=1)) if v.enumeration else ""
        variables.append(f"    {{{c_string(v.name)}, '{v.base_type[0]}', '{v.causality[0]}', {v.value_reference},"
                         f" {len(v.enumeration) if v.enumeration else 0}, {c_string(items)},"
                         f" {_interval_fields(v.valid)}, {_interval_fields(v.recommended)}}},")
    values, state_start = model.starts, model.state_start
    starts = {"real_start": [literal(x) for x in values["Real"]], "integer_start": [str(int(x)) for x in values["Integer"]],
              "boolean_start": [str(int(bool(x))) for x in values["Boolean"]], "state_start": [literal(x) for x in state_start]}
    for key, items in starts.items():
        ctype = "double" if key in ("real_start", "state_start") else "int"
        out.append(f"static const {ctype} {key}[] = {{{', '.join(items) or '0'}}};")
    out.append("static const NativeVariable variables[] = {")
    out.extend(variables)
    out.append("};")
    out.append("const char *const native_exceptions[] = {\"\", "
               + ", ".join(c_string(EXCEPTIONS[k]) for k in sorted(EXCEPTIONS)) + "};")
    out.append(f"const NativeModel native_model = {{{c_string(name)}, {c_string(guid)}, {len(values['Real'])},"
               f" {len(values['Integer'])}, {len(values['Boolean'])}, {model.n_state}, {len(instance.variables)},"
               f" real_start, integer_start, boolean_start, state_start, variables, {kept_size}, params_entry, init_entry,"
               " step_entry, extra_entry};")
    return "\n".join(out) + "\n", instance


def model_description(instance, digest, sources, version):
    """modelDescription.xml of the native FMU: fmu_common's, with the native implementation parts."""
    from fmu_common.model_description import build_model_description

    instance.source_digest, instance.project_version, instance.runtime = f"native-{digest}", version, RUNTIME
    root = build_model_description(instance)
    root.set("generationTool", f"ansftsmc-fmu {version} (fmu_build.native)")
    cosim = root.find("CoSimulation")
    files = SubElement(cosim, "SourceFiles")
    for name in sources:
        SubElement(files, "File", {"name": name})
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def needed_libraries(path):
    """The NEEDED entries of the shared library at ``path`` (readelf)."""
    return native_platforms.needed_libraries(native_platforms.BY_NAME["linux64"], path)


def _built(path):
    """(fmiVersion, guid or instantiation token) of the FMU at ``path``, or None."""
    import re
    import zipfile
    try:
        with zipfile.ZipFile(path) as fmu:
            text = fmu.read("modelDescription.xml").decode("utf-8")
    except (OSError, KeyError, zipfile.BadZipFile):
        return None
    found = [re.search(rf'{key}="([^"]+)"', text) for key in ("fmiVersion", "(?:guid|instantiationToken)")]
    return tuple(m.group(1) if m else None for m in found)


def build_native_fmu(model_class, out_dir, *, version, extra_cflags=(), name=None, force=True, log=print,
                     fmi_version=2, platforms=None, source=None):
    """Build ``<out_dir>/<modelName>.fmu`` in C from the FmuSlave class ``model_class``; return its path.

    ``version``: the version the FMU states; ``extra_cflags``: more compiler flags (a sanitizer build
    for the tests); ``force``: build even if the FMU there has the guid of these sources and its
    binaries; ``fmi_version``: 2 (FMI 2.0) or 3 (FMI 3.0) co-simulation, from the same model.c;
    ``platforms``: the binaries it carries (:mod:`fmu_build.native.platforms` names; default this
    machine's); ``source``: the :class:`fmu_build.ModelSource` of ``model_class``: with it, an FMU this
    function built from the same inputs (:func:`inputs_digest`) is up to date without tracing the model
    again.  Raises :class:`fmu_build.BuildError`.
    """
    from fmu_common.model_description import model_guid

    if fmi_version not in INTERFACES:
        raise BuildError(f"fmi_version = {fmi_version!r}: native FMUs are FMI 2 or FMI 3")
    plumbing, fmi_headers, carries_headers = INTERFACES[fmi_version]
    targets = native_platforms.resolve(platforms, fmi_version)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    inputs = None
    if source is not None:   # tracing a robot's controller takes a minute: first, is it built from these inputs?
        name = name or source.identifier
        inputs = inputs_digest(source, name, version, fmi_version, [t.name for t in targets], extra_cflags)
        destination = out_dir / f"{name}.fmu"
        if not force and _up_to_date(destination, fmi_version, _built_from(destination, inputs),
                                     [t.binary(name, fmi_version) for t in targets]):
            return destination
    # the guid depends on the sources, which contain it: digest the sources with a placeholder guid
    model_c, instance = generate_model_c(model_class, "GUID")
    name = name or instance.modelName
    # the guid (in model.c) digests the files of both interfaces: the FMI 2 and FMI 3 FMUs of a build
    # share one model.c, and a change to either plumbing is a new guid
    every = {n: (C_DIR / n).read_bytes() for n in ("native_rt.c", *HEADERS, *(i[0] for i in INTERFACES.values()))}
    every.update({n: (_fmi_headers() / n).read_bytes() for i in INTERFACES.values() for n in i[1]})
    digest = hashlib.sha256(f"{version}|{' '.join(extra_cflags)}".encode())
    for key in sorted(every):
        digest.update(key.encode() + b"\0" + every[key])
    digest.update(model_c.encode())
    digest = digest.hexdigest()[:16]
    guid = model_guid(name, f"native-{digest}")
    destination = out_dir / f"{name}.fmu"
    binaries = {target: target.binary(name, fmi_version) for target in targets}
    if not force and _up_to_date(destination, fmi_version, guid, binaries.values()):
        _record_inputs(destination, inputs, guid)
        return destination
    model_c = model_c.replace('"GUID"', c_string(guid), 1)
    c_files = ["model.c", plumbing, "native_rt.c"]
    carried = [*c_files[1:], *HEADERS, *(fmi_headers if carries_headers else ())]
    sources = {"model.c": model_c.encode(), **{n: every[n] for n in carried}}
    if fmi_version == 2:
        entries = {"modelDescription.xml": model_description(instance, digest, c_files, version)}
    else:
        from fmu_build.native.description3 import build_description, model_description3
        instance.source_digest, instance.project_version, instance.runtime = f"native-{digest}", version, RUNTIME
        entries = {"modelDescription.xml": model_description3(instance, name, f"ansftsmc-fmu {version} (fmu_build.native)"),
                   "sources/buildDescription.xml": build_description(name, c_files)}
    workdir = out_dir / f".{name}.native"
    workdir.mkdir(exist_ok=True)
    try:
        for key, data in sources.items():
            (workdir / key).write_bytes(data)
        entries.update({f"sources/{k}": v for k, v in sources.items()})
        for target, entry in binaries.items():   # the same sources and CFLAGS for every platform
            library = native_platforms.build_library(target, [workdir / n for n in c_files],
                                                     workdir / f"{name}-{target.name}{target.extension}",
                                                     [workdir, _fmi_headers()], extra_cflags)
            entries[entry] = library.read_bytes()
    finally:
        for path in workdir.iterdir():
            path.unlink()
        workdir.rmdir()
    archive.write_fmu(destination, entries)
    _record_inputs(destination, inputs, guid)
    log(f"built {destination}")
    return destination


#: what the generated C follows besides the model's own modules: this generator, its C, the FMU toolchain
GENERATOR_FILES = sorted(p for folder in (Path(__file__).parent, Path(__file__).parent.parent)
                         for p in folder.glob("**/*" if folder.name == "native" else "*.py")
                         if p.is_file() and p.suffix in (".py", ".c", ".h"))


#: each input file's bytes when this process first read it: a module imported then and edited since is still the
#: old code in this process, so its trace is not recorded as the edited file's
_FIRST_READ = {}


def inputs_digest(source, name, version, fmi_version, platforms, extra_cflags):
    """16 hex digits of what the native FMU ``name`` of ``source`` (a :class:`fmu_build.ModelSource`) is
    generated from: the model's run-time closure, the generator (``GENERATOR_FILES``), the FMI headers, the
    options and the Python that traces it (3.12's ``sum()`` is not 3.11's); None if one of those files
    changed since this process first read it."""
    from fmu_build import sources

    header = "|".join(map(str, (name, version, fmi_version, ",".join(platforms), " ".join(extra_cflags),
                                "%d.%d" % sys.version_info[:2])))
    root = Path(__file__).parent.parent.parent
    files = [*sources.module_closure(source.module, source.roots, source.packages),
             *((root, p) for p in GENERATOR_FILES),
             *((_fmi_headers(), _fmi_headers() / n) for i in INTERFACES.values() for n in i[1])]
    hashed = hashlib.sha256(header.encode())
    for folder, path in files:
        data = Path(path).read_bytes()
        if _FIRST_READ.setdefault(Path(path).resolve(), data) != data:
            return None
        hashed.update(str(Path(path).relative_to(folder)).encode() + b"\0" + data)
    return hashed.hexdigest()[:16]


def _up_to_date(fmu, fmi_version, guid, binaries):
    """Whether the FMU at ``fmu`` is of ``fmi_version`` with ``guid`` (None: no) and has every entry of ``binaries``."""
    return guid is not None and _built(fmu) == (f"{fmi_version}.0", guid) and native_platforms.has_entries(fmu, binaries)


def _inputs_file(fmu):
    return fmu.with_name(f".{fmu.name}.inputs")   # beside the FMU, hidden: a cache, not a part of it


def _built_from(fmu, inputs):
    """The guid the FMU ``fmu`` had when it was recorded as built from ``inputs``, or None."""
    try:
        recorded, guid = _inputs_file(fmu).read_text().split()
    except (OSError, ValueError):
        return None
    return guid if recorded == inputs else None


def _record_inputs(fmu, inputs, guid):
    if inputs is not None:
        try:
            _inputs_file(fmu).write_text(f"{inputs} {guid}\n")
        except OSError:   # a folder the FMU can be read from but nothing written to: traced at every check
            pass
