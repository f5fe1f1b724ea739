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
