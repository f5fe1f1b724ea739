"""resources/start_values.json in a native FMU against its Python twin, the independent reference (json.loads
and FmuSlave._apply_start_values): the same statuses, messages and values, for files the mutation run of the
C runtime (tools/mutation.py run native_c) showed untested: characters of three UTF-8 bytes, surrogate pairs
at their bounds, bad \\u escapes, empty containers, an empty object."""
import zipfile

import pytest

from ansftsmc.build import build_fmu
from fmi_helpers import ERROR, OK, Instance

pytestmark = pytest.mark.slow   # a native FMU built


@pytest.fixture(scope="module")
def native_dir(tmp_path_factory):
    directory = tmp_path_factory.mktemp("native_start")
    build_fmu("ANSFTSMC", directory, force=True, log=lambda *_: None, native=True)
    return directory


@pytest.fixture(scope="module")
def python_dir(lean_build):
    return lean_build("ANSFTSMC")


def run(fmu, text, copy):
    """The statuses, values and messages of instantiating, initialising, reading and resetting a copy of
    ``fmu`` whose resources/start_values.json is ``text``."""
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(copy, "w") as target:
        for item in source.infolist():
            target.writestr(item, source.read(item))
        target.writestr("resources/start_values.json", text)
    instance = Instance(copy, setup=False)
    try:
        statuses = [instance.status("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)]
        if statuses[0] == OK:
            statuses += [instance.status("fmi2EnterInitializationMode"), instance.status("fmi2ExitInitializationMode")]
        statuses += [[repr(x) for x in instance.get_real(["k1", "epsilon"])[1]], instance.status("fmi2Reset"),
                     instance.status("fmi2EnterInitializationMode")]
        return statuses, [(level, text) for level, text in instance.messages if level in ("Error", "Warning")]
    finally:
        instance.free()


CASES = [
    # a key of characters of three UTF-8 bytes (U+0800..U+FFFF): put_utf8's middle branch, in the message
    '{"\\u20ac\\u4e2d\\u0800\\uffe1": 1}', '{"k1": 2.5, "\u20ac\u4e2d": 1}',
    # surrogate pairs at the low surrogate's lower bound (characters Python's repr shows as they are)
    '{"\\ud83d\\udc00": 1}', '{"\\ud800\\udc00": 1}',
    # bad \\u escapes: the position of the u in the message, alone or after a high surrogate
    '{"k1": "\\u12"}', '{"k1": "\\u12g4"}', '{"k1": "\\ud83d\\u12"}', '{"\\ud83d\\uzzzz": 1}',
    # an integer at the bounds of a 32-bit int (it fits; the parameter check then refuses it, as in Python)
    '{"switching": 2147483647}', '{"switching": -2147483648}',
    # empty containers: the position after them (a value is still refused, the rest still parsed)
    '{}', ' { } ', '{"k1": [], "nope": 1}', '{"k1": {}}', '{"k1": [[], {}], "epsilon": 0.5}', '{"k1": 1.5} {}',
    # numbers at the end of the file, with an exponent sign, and an integer
    '{"k1": 2}', '{"k1": 1e+1}', '{"epsilon": 2.5E-1}', '{"k1": 1e', '{"k1": -', '{"k1": 3',
]


@pytest.mark.parametrize("text", CASES)
def test_a_start_values_file_is_read_as_by_the_python_fmu(native_dir, python_dir, tmp_path, text):
    python = run(python_dir / "ANSFTSMC.fmu", text, tmp_path / "python.fmu")
    native = run(native_dir / "ANSFTSMC.fmu", text, tmp_path / "native.fmu")
    assert native == python


@pytest.mark.parametrize("value", [2 ** 31, -2 ** 31 - 1, 10 ** 20])
def test_an_integer_start_value_beyond_32_bits_is_refused_by_the_native_fmu_saying_why(native_dir, tmp_path, value):
    # FMI 2.0's Integer is a 32-bit int: the native FMU cannot hold the value (the Python FMU's int can, so
    # there is no twin to compare with here); it refuses it at instantiation, naming the variable, the value
    # and the reason, and its error state answers the calls after it
    statuses, messages = run(native_dir / "ANSFTSMC.fmu", f'{{"switching": {value}}}', tmp_path / "native.fmu")
    assert statuses[0] == ERROR
    assert messages[0] == ("Error", "fmi2Instantiate: cannot use resources/start_values.json: "
                                    f"switching = {value} does not fit an FMI Integer (32 bits) in a native FMU")
