"""The FMU toolchain (fmu_build) on its own: it imports nothing of the study or of a particular
model, and builds a model of the tests' own (tests/models/toolchain_demo) that runs in fmpy."""
import shutil
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import simulate_fmu

import fmu_build
from boundaries import ROOT, foreign_imports, loaded_in_isolation, modules_of
from fmu_build import BuildError, ModelSource, module_closure

MODELS = Path(__file__).resolve().parent / "models"
#: the packages fmu_build must not know: the study, the models, the co-simulation library
FOREIGN = ("ansftsmc", "fmu_plant", "fmu_controller", "fmu_trajectory", "cosim")
PACKAGES = ("fmu_common", "toolchain_demo")


def ramp(roots=(MODELS, ROOT)):
    return ModelSource("Ramp", "toolchain_demo.fmu", "Ramp", tuple(roots), PACKAGES)


def test_the_toolchain_imports_nothing_of_the_study_or_a_model():
    assert foreign_imports("fmu_build", FOREIGN) == []


def test_the_toolchain_imports_with_only_itself_and_the_fmi_plumbing_on_the_path(tmp_path):
    modules = modules_of("fmu_build")
    assert "fmu_build.python.build" in modules
    assert loaded_in_isolation(["fmu_build", "fmu_common"], modules, FOREIGN, tmp_path) == []


def test_the_closure_is_what_the_model_imports():
    files = {str(path.relative_to(root)) for root, path in module_closure("toolchain_demo.fmu", (MODELS, ROOT),
                                                                         PACKAGES)}
    assert {"toolchain_demo/fmu.py", "toolchain_demo/law.py", "toolchain_demo/__init__.py",
            "fmu_common/slave.py", "fmu_common/__init__.py"} <= files
    assert "toolchain_demo/unused.py" not in files
    assert not [f for f in files if f.split("/")[0] not in PACKAGES]
    with pytest.raises(ImportError, match="toolchain_demo.missing is not found"):
        module_closure("toolchain_demo.missing", (MODELS, ROOT), PACKAGES)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ramp")
    return fmu_build.build_fmu(ramp(), folder, version="9.9", log=lambda *_: None, self_contained=False)


def test_a_model_of_the_tests_own_runs_in_fmpy(built):
    result = simulate_fmu(str(built), stop_time=1.0, output_interval=0.25, fmi_type="CoSimulation",
                          start_values={"rate": 3.0, "y0": 0.5})
    assert list(result["y"]) == pytest.approx([0.5 + 3.0 * t for t in result["time"]], abs=1e-12)
    with zipfile.ZipFile(built) as archive:
        names = archive.namelist()
        description = archive.read("modelDescription.xml").decode()
    carried = {n.split("/", 2)[2] for n in names if n.startswith("resources/_fmu_Ramp_")}
    assert "toolchain_demo/law.py" in carried and "toolchain_demo/unused.py" not in carried
    assert ' version="9.9"' in description


def test_a_rebuild_is_the_same_bytes_and_an_up_to_date_fmu_is_not_rebuilt(built, tmp_path):
    again = fmu_build.build_fmu(ramp(), tmp_path, version="9.9", log=lambda *_: None, self_contained=False)
    assert again.read_bytes() == built.read_bytes()
    logged = []
    fmu_build.build_fmu(ramp(), tmp_path, version="9.9", log=logged.append, self_contained=False)
    assert logged == []                                        # up to date: nothing built
    assert fmu_build.fmu_guid(again) == fmu_build.fmu_guid(built) is not None


def test_the_digest_follows_the_imported_sources_and_the_version_only(tmp_path):
    from fmu_build.python.build import source_digest

    shutil.copytree(MODELS / "toolchain_demo", tmp_path / "toolchain_demo")
    source = ramp((tmp_path, ROOT))
    before = source_digest(source, "1", self_contained=False)
    (tmp_path / "toolchain_demo" / "unused.py").write_text("VALUE = 2.0\n")
    assert source_digest(source, "1", self_contained=False) == before
    assert source_digest(source, "2", self_contained=False) != before
    law = tmp_path / "toolchain_demo" / "law.py"
    law.write_text(law.read_text().replace("y + rate * h", "y + h * rate"))
    assert source_digest(source, "1", self_contained=False) != before


def test_an_unknown_backend_is_an_error_naming_the_backends(tmp_path):
    with pytest.raises(BuildError, match=r"backend 'rust' is unknown; the backends are python"):
        fmu_build.build_fmu(ramp(), tmp_path, version="1", backend="rust")


def test_the_native_backend_builds_the_same_model_to_the_same_numbers(built, tmp_path):
    native = fmu_build.build_fmu(ramp(), tmp_path, version="9.9", backend="native", log=lambda *_: None)
    with zipfile.ZipFile(native) as archive:
        assert "sources/model.c" in archive.namelist()
        assert not [n for n in archive.namelist() if "python" in n.lower()]
    results = [simulate_fmu(str(path), stop_time=1.0, output_interval=0.1, fmi_type="CoSimulation",
                            start_values={"rate": 0.3, "y0": 0.1}) for path in (built, native)]
    assert [float(y).hex() for y in results[0]["y"]] == [float(y).hex() for y in results[1]["y"]]
    logged = []
    assert fmu_build.build_fmu(ramp(), tmp_path, version="9.9", backend="native", log=logged.append) == native
    assert logged == []                                        # up to date: not built again



def test_a_native_fmu_built_from_the_same_inputs_is_up_to_date_without_tracing(tmp_path, monkeypatch):
    from fmu_build.native import build as native_build

    shutil.copytree(MODELS / "toolchain_demo", tmp_path / "toolchain_demo")
    source, out, law = ramp((tmp_path, ROOT)), tmp_path / "out", tmp_path / "toolchain_demo" / "law.py"
    fmu = fmu_build.build_fmu(source, out, version="1", backend="native", log=lambda *_: None)
    traced, trace = [], native_build.generate_model_c
    monkeypatch.setattr(native_build, "generate_model_c", lambda *a: traced.append(a) or trace(*a))

    def build(version="1", **options):
        logged = []
        assert fmu_build.build_fmu(source, out, version=version, backend="native", log=logged.append,
                                   **options) == fmu
        return logged, len(traced)

    assert build() == ([], 0)                                  # the same inputs: neither traced nor built
    (tmp_path / "toolchain_demo" / "unused.py").write_text("VALUE = 2.0\n")
    assert build() == ([], 0)                                  # not a module the model imports
    before = fmu.read_bytes()
    law.write_text(law.read_text().replace("y + rate * h", "y + h * rate"))
    # this process still runs the law it imported: traced, to the same C, and not recorded as the edited law's
    assert build() == ([], 1) and build() == ([], 2)

    def new_process():   # what a new process would have: no module of the demo imported, no file read
        for module in [m for m in sys.modules if m.split(".")[0] == "toolchain_demo"]:
            monkeypatch.delitem(sys.modules, module)
        monkeypatch.setattr(native_build, "_FIRST_READ", {})

    new_process()
    assert build() == ([f"built {fmu}"], 3) and fmu.read_bytes() != before    # another law: another C
    new_process()
    law.write_text(law.read_text() + "# a comment\n")
    assert build() == ([], 4)                                  # traced (the inputs changed) to the same C: kept
    assert build() == ([], 4)                                  # and recorded: not traced again
    assert build("2") == ([f"built {fmu}"], 5)                 # another version
    assert build("2", fmi_version=3) == ([f"built {fmu}"], 6)  # another FMI version in its place
    assert build("2") == ([f"built {fmu}"], 7)
    current = fmu.read_bytes()
    fmu.write_bytes(before)                                    # another FMU of that name, the record left
    assert build("2") == ([f"built {fmu}"], 8) and fmu.read_bytes() == current
    record = out / f".{fmu.name}.inputs"
    record.unlink()
    record.mkdir()                                             # nothing can be recorded: still built, traced
    assert build("2") == ([], 9) and build("2") == ([], 10)   # up to date by its guid at each check
    names = {str(p.relative_to(ROOT)) for p in native_build.GENERATOR_FILES}
    assert {"fmu_build/native/trace.py", "fmu_build/native/emit.py", "fmu_build/native/compiler.py",
            "fmu_build/native/c/native_rt.c", "fmu_build/native/c/native_plumbing.h",
            "fmu_build/native/c/native_fmi3.c", "fmu_build/sources.py"} <= names

# ---- the parts of the toolchain on their own --------------------------------------------------------

def test_an_archive_is_sorted_deflated_with_one_valid_time_and_unix_modes(tmp_path):
    # bugs caught: entries stored uncompressed (a self-contained FMU carries a whole CPython), an invalid
    # DOS date, a shared library extracted without its execute bit, a data file written executable
    import datetime
    import stat
    from fmu_build.archive import write_fmu
    entries = {"resources/model.py": b"x = 1\n" * 200, "binaries/linux64/Ramp.so": b"\x7fELF" + bytes(500),
               "resources/runtime/lib/libpython3.11.so.1.0": bytes(300), "modelDescription.xml": b"<a/>"}
    write_fmu(tmp_path / "a.fmu", entries)
    with zipfile.ZipFile(tmp_path / "a.fmu") as archive:
        infos = archive.infolist()
        assert [i.filename for i in infos] == sorted(entries)
        assert {i.filename: archive.read(i) for i in infos} == entries
    assert {i.compress_type for i in infos} == {zipfile.ZIP_DEFLATED}
    assert len({i.date_time for i in infos}) == 1
    datetime.datetime(*infos[0].date_time)      # a date that exists (raises otherwise)
    modes = {i.filename: stat.S_IMODE(i.external_attr >> 16) for i in infos}
    assert modes == {"resources/model.py": 0o644, "binaries/linux64/Ramp.so": 0o755,
                     "resources/runtime/lib/libpython3.11.so.1.0": 0o755, "modelDescription.xml": 0o644}


def test_shared_libraries_are_told_by_their_names():
    from fmu_build.archive import is_binary
    assert all(map(is_binary, ("binaries/linux64/M.so", "binaries/win64/M.dll", "binaries/darwin64/M.dylib",
                               "lib/libpython3.11.so.1.0", "lib/libffi.so.8")))
    assert not any(map(is_binary, ("resources/model.py", "resources/solib.txt", "sources/so.c",
                                   "documentation/also.html")))


def test_a_failed_write_leaves_neither_a_partial_archive_nor_a_changed_destination(tmp_path):
    # bug caught: the ".part" file left behind when the final rename fails (here: the name is a folder)
    from fmu_build.archive import write_fmu
    (tmp_path / "a.fmu").mkdir()
    with pytest.raises(OSError):
        write_fmu(tmp_path / "a.fmu", {"modelDescription.xml": b"<a/>"})
    assert [p.name for p in tmp_path.iterdir()] == ["a.fmu"] and (tmp_path / "a.fmu").is_dir()


def test_the_guid_of_an_fmu_on_disk_or_none(tmp_path):
    from fmu_build.archive import fmu_guid, write_fmu
    write_fmu(tmp_path / "a.fmu", {"modelDescription.xml": b'<fmiModelDescription fmiVersion="2.0" guid="{1-2}"/>'})
    assert fmu_guid(tmp_path / "a.fmu") == "{1-2}"
    write_fmu(tmp_path / "b.fmu", {"modelDescription.xml": b'<fmiModelDescription fmiVersion="2.0"/>'})
    write_fmu(tmp_path / "c.fmu", {"resources/x": b""})
    (tmp_path / "d.fmu").write_text("not a zip")
    assert [fmu_guid(tmp_path / f"{n}.fmu") for n in "bcde"] == [None] * 4       # e: no file


def test_the_private_package_takes_exactly_the_imports_of_the_runtime_packages():
    # bugs caught: a package whose name only starts like a run-time one made private, an indented import
    # (inside a function) left public, a relative import or a mention in a string rewritten
    from fmu_build.sources import privatise
    text = ("from fmu_common.slave import FmuSlave\nimport fmu_common.linalg as la\nimport fmu_commonx\n"
            "def f():\n    from toolchain_demo import law\n    return 'from fmu_common import x'\n"
            "from . import law\nimport numpy\n")
    assert privatise(text, "_fmu_M_0123", PACKAGES) == (
        "from _fmu_M_0123.fmu_common.slave import FmuSlave\nimport _fmu_M_0123.fmu_common.linalg as la\n"
        "import fmu_commonx\ndef f():\n    from _fmu_M_0123.toolchain_demo import law\n"
        "    return 'from fmu_common import x'\nfrom . import law\nimport numpy\n")


def test_the_digest_names_each_file_by_its_path_under_its_root(tmp_path):
    # bugs caught: a file renamed, or its folder moved, without a new digest (the FMU's private package is
    # named by it); the digest depending on where the checkout lies
    from fmu_build.sources import digest
    for root in ("one", "two"):
        (tmp_path / root / "p").mkdir(parents=True)
        (tmp_path / root / "p" / "a.py").write_text("A = 1\n")
        (tmp_path / root / "p" / "b.py").write_text("A = 1\n")
    one, two = tmp_path / "one", tmp_path / "two"
    first = digest("h", [(one, one / "p" / "a.py")])
    assert len(first) == 16 and int(first, 16) >= 0
    assert digest("h", [(two, two / "p" / "a.py")]) == first                 # the same sources elsewhere
    assert digest("h", [(one, one / "p" / "b.py")]) != first                 # same bytes, another name
    assert digest("h", [(one / "p", one / "p" / "a.py")]) != first           # another package path
    assert digest("g", [(one, one / "p" / "a.py")]) != first


def test_a_model_class_is_imported_from_its_roots_and_the_path_restored(tmp_path):
    from fmu_build.sources import model_class
    before = list(sys.path)
    assert model_class(ramp()).__name__ == "Ramp"
    assert sys.path == before


def test_the_private_package_holds_each_file_of_the_closure_at_its_path(tmp_path):
    # bug caught: a module two folders without __init__.py deep (namespace packages, which the closure
    # follows) not staged, its folders not made
    from fmu_build.sources import module_closure, stage
    root = tmp_path / "src"
    (root / "deep" / "a" / "b").mkdir(parents=True)
    (root / "deep" / "__init__.py").write_text("from deep.a.b.leaf import VALUE\n")
    (root / "deep" / "a" / "b" / "leaf.py").write_text("from fmu_common import slave\nVALUE = 1\n")
    source = ModelSource("Deep", "deep", "Deep", (root,), ("deep",))
    files = module_closure("deep", (root,), ("deep",))
    assert [str(p.relative_to(root)) for _, p in files] == ["deep/__init__.py", "deep/a/b/leaf.py"]
    (tmp_path / "staging").mkdir()
    target, package = stage(tmp_path / "staging", source, files, "0123456789abcdef", "the title")
    assert package == "_fmu_Deep_0123456789abcdef" and target == tmp_path / "staging" / package
    staged = sorted(str(p.relative_to(target)) for p in target.rglob("*.py"))
    assert staged == ["__init__.py", "deep/__init__.py", "deep/a/b/leaf.py"]
    assert (target / "__init__.py").read_text() == '"""the title"""\n'
    assert (target / "deep" / "__init__.py").read_text() == f"from {package}.deep.a.b.leaf import VALUE\n"
    assert (target / "deep/a/b/leaf.py").read_text() == "from fmu_common import slave\nVALUE = 1\n"  # not a package of it


def test_a_copy_with_start_values_has_the_builds_one_fixed_time(built, tmp_path):
    # the copy (fmu_build/start_values.py) writes its added entry with a time of its own: a build time
    # other than it would leave a copy with two times, which a rebuild of the copy would not reproduce
    from fmu_build.start_values import with_start_values
    copy = with_start_values(built, {"rate": 2.0}, tmp_path / "copy.fmu")
    with zipfile.ZipFile(built) as original, zipfile.ZipFile(copy) as second:
        times = {item.date_time for item in original.infolist()}
        assert "resources/start_values.json" in second.namelist()
        assert len(times) == 1 and {item.date_time for item in second.infolist()} == times
