"""Inside a mutation-testing child (tools/mutation.py): the FMU build with the clean FMUs as a cache.

:func:`install` wraps :mod:`ansftsmc.build` so that

* ``build_all`` (the test session's ``fmu_dir`` fixture) first copies the clean FMUs into the
  folder and then builds *without* ``force``: the project's own up-to-date check (the digest of
  each model's run-time closure is in its guid) rebuilds exactly the models whose closure
  contains the mutated file, and leaves the others, byte-identical to a rebuild, as they are;
* every FMU whose closure contains the mutated file is checked to hold the mutated text (as the
  build writes it, imports made private); a mismatch is recorded in :data:`INVALID` and the
  mutant is reported ``invalid`` instead of killed or survived;
* the C shim, not under test, is copied from the one compiled for the clean FMUs.
"""
import shutil
import zipfile
from pathlib import Path

INVALID = []
VERIFIED = []


def install(tree, cache, mutated):
    import ansftsmc.build as build
    import ansftsmc.robots as robots
    import fmu_build.python.build as backend
    from fmu_build.sources import privatise

    tree = Path(tree)
    if Path(build.ROOT) != tree:
        INVALID.append(f"ansftsmc.build.ROOT is {build.ROOT}, not the mutated tree {tree}")
        return
    if cache is None:
        return
    cache = Path(cache)
    original_build_fmu, original_build_all = build.build_fmu, build.build_all
    mutated_path = (tree / mutated).resolve() if mutated else None

    def compile_shim(workdir, model, guid=None, script=None, runtime=None):   # one lean shim for all, no checks
        target = Path(workdir) / f"{model}.so"
        shutil.copyfile(cache / "shim.so", target)
        shutil.copyfile(cache / "libansftsmc_coordinator.so", Path(workdir) / "libansftsmc_coordinator.so")
        return target, None

    def check(path, model, module, roots):
        if mutated_path is None:
            return
        closure = [p.resolve() for _, p in build.module_closure(module, roots)]
        if mutated_path not in closure:
            return
        text = mutated_path.read_text()
        with zipfile.ZipFile(path) as archive:
            names = [n for n in archive.namelist() if n.startswith("resources/_fmu_")
                     and n.endswith("/" + mutated)]
            ok = False
            for name in names:
                package = name.split("/")[1]
                if archive.read(name).decode() == privatise(text, package, build.RUNTIME_PACKAGES):
                    ok = True
        if ok:
            VERIFIED.append(model)
        else:
            INVALID.append(f"{path.name} does not hold the mutated {mutated}")

    # lean FMUs: the mutants are of the Python code, which runs the same in either form, and one
    # shim serves every lean FMU (a self-contained FMU's shim names the libraries it carries)
    # (a native build, which carries no Python, is passed through as asked)
    def build_fmu(model, build_dir=build.DEFAULT_BUILD_DIR, force=False, log=print, module=None,
                  class_name=None, roots=(build.ROOT,), self_contained=True, native=False, **options):
        if native:
            return original_build_fmu(model, build_dir, force, log, module, class_name, roots, native=True, **options)
        path = original_build_fmu(model, build_dir, force, log, module, class_name, roots, self_contained=False,
                                  **options)
        check(Path(path), model, module or build.BY_NAME[model].module, tuple(Path(r) for r in roots))
        return path

    def build_all(build_dir=build.DEFAULT_BUILD_DIR, force=False, models=None, log=print, self_contained=True,
                  native=False):
        if native:
            return original_build_all(build_dir, force, models, log, native=True)
        build_dir = Path(build_dir)
        build_dir.mkdir(parents=True, exist_ok=True)
        for fmu in cache.glob("*.fmu"):
            if not (build_dir / fmu.name).exists():
                shutil.copyfile(fmu, build_dir / fmu.name)
        return original_build_all(build_dir, False, models, log, self_contained=False)

    backend._compile_shim = compile_shim
    build.build_fmu = build_fmu
    build.build_all = build_all
    robots.build_fmu = build_fmu


# ---- C mutants (fmu_build/native/c) ------------------------------------------------------------------------

STILLBORN = []   # the native build's compiler refused the mutated C
REACHED = []     # the libraries compiled from the mutated C


def _includes(path, folder, seen=None):
    """The files of ``folder`` that the C file ``path`` includes with ``#include "..."``, transitively."""
    import re
    seen = set() if seen is None else seen
    for name in re.findall(r'^\s*#\s*include\s+"([^"]+)"', Path(path).read_text(), re.MULTILINE):
        if name not in seen and (Path(folder) / name).is_file():
            seen.add(name)
            _includes(Path(folder) / name, folder, seen)
    return seen


def c_precheck(tree, mutated, original):
    """Before the tests, compile the mutated C file as the native build does (its flags, ``-Werror``) in
    every translation unit of ``fmu_build/native/c`` that holds it: ``"stillborn"`` if the compiler refuses
    it; ``"identical"`` if every such object file is byte for byte the original's and no generated
    ``model.c`` includes the file (nothing any test can run differs: e.g. a line in an ``#ifdef _WIN32``
    block, a dead store); else None.  ``original``: the unmutated bytes."""
    import re
    import subprocess
    import tempfile
    import fmu_build.native.build as native_build
    from fmu_build.native.compiler import C_DIR, CFLAGS, compiler

    tree, c_dir = Path(tree), Path(C_DIR)
    name = Path(mutated).name
    if (tree / mutated).resolve().parent != c_dir.resolve():
        return None
    units = sorted(p.name for p in c_dir.glob("*.c") if p.name == name or name in _includes(p, c_dir))
    generator = "".join(p.read_text() for p in (tree / "fmu_build" / "native").glob("*.py"))
    in_generated = name.endswith(".h") and name in re.findall(r'#include \\?"([\w.]+)\\?"', generator)
    identical = bool(units) and not in_generated
    with tempfile.TemporaryDirectory(prefix="cmutant") as scratch:
        for version in ("mutant", "original"):
            folder = Path(scratch) / version
            shutil.copytree(c_dir, folder)
            if version == "original":
                (folder / name).write_bytes(original)
            for unit in units:
                command = [compiler(), *CFLAGS, "-c", "-I.", f"-I{native_build._fmi_headers()}", "-o",
                           f"{unit}.o", unit]
                result = subprocess.run(command, cwd=folder, capture_output=True, text=True)
                if result.returncode != 0:
                    if version == "original":
                        raise RuntimeError(f"the original {unit} does not compile: {result.stderr[:2000]}")
                    print(f"MUTATION STILLBORN: {unit}: {result.stderr[:2000]}")
                    return "stillborn"
        for unit in units:
            same = (Path(scratch) / "mutant" / f"{unit}.o").read_bytes() == \
                (Path(scratch) / "original" / f"{unit}.o").read_bytes()
            identical = identical and same
    if identical:
        print(f"MUTATION IDENTICAL: {', '.join(units)} compile to the original's object code")
        return "identical"
    return None


def watch_c(tree, mutated):
    """Wrap the native build's one compiler call: record each library compiled from the mutated C file (a
    source, or a header in an include folder or a source's folder with the mutated text) in :data:`REACHED`,
    and a compile error of one in :data:`STILLBORN`."""
    import fmu_build.native.compiler as compiler
    from fmu_build.errors import BuildError

    path = (Path(tree) / mutated).resolve()
    name, text = path.name, path.read_bytes()
    original = compiler.compile_shared

    def holds(sources, include_dirs):
        if name.endswith(".c"):
            return any(Path(s).name == name and Path(s).read_bytes() == text for s in sources)
        folders = [Path(d) for d in include_dirs] + [Path(s).parent for s in sources]
        return any((d / name).is_file() and (d / name).read_bytes() == text for d in folders)

    def compile_shared(sources, output, include_dirs=(), extra=(), cc=None):
        sources, include_dirs = list(sources), list(include_dirs)
        mutant = holds(sources, include_dirs)
        try:
            result = original(sources, output, include_dirs, extra, cc)
        except BuildError as exc:
            if mutant:
                STILLBORN.append(f"{output}: {str(exc)[:500]}")
            raise
        if mutant:
            REACHED.append(str(output))
        return result

    compiler.compile_shared = compile_shared
