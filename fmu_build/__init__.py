"""fmu_build turns a model class (an ``fmu_common.slave.FmuSlave``) into an FMI co-simulation FMU.

It knows nothing of any particular model or study: it is given a :class:`ModelSource` (which class,
in which module, under which folders, with which run-time packages) and builds its FMU.  Backends:

* ``"python"`` (:mod:`fmu_build.python`): the FMU runs the model's own Python, through pythonfmu and
  a C shim, self-contained (it carries its CPython) or lean.
* ``"native"`` (:mod:`fmu_build.native`): the FMU is C generated from the model's own Python (traced),
  equal to the Python FMU bit for bit, with its sources inside and no Python in its binary.
"""
from fmu_build.archive import fmu_guid
from fmu_build.errors import BuildError
from fmu_build.sources import ModelSource, module_closure

BACKENDS = ("python", "native")


def build_fmu(source, build_dir, *, version, backend="python", force=False, log=print, **options):
    """Build the FMU of ``source`` into ``build_dir`` with ``backend`` (unless up to date, or
    ``force``) and return its path; ``version`` is the version the FMU states, ``options`` the
    backend's own (the Python backend: ``self_contained``).  Raises :class:`BuildError`."""
    if backend == "python":
        from fmu_build.python.build import build_fmu as build
        return build(source, build_dir, version=version, force=force, log=log, **options)
    if backend == "native":
        from fmu_build.native.build import build_native_fmu
        from fmu_build.sources import model_class
        return build_native_fmu(model_class(source), build_dir, version=version, name=source.identifier,
                                force=force, log=log, source=source, **options)
    raise BuildError(f"backend {backend!r} is unknown; the backends are {', '.join(BACKENDS)}")


__all__ = ["BACKENDS", "BuildError", "ModelSource", "build_fmu", "fmu_guid", "module_closure"]
