"""The FMI plumbing of a native FMU (native_plumbing.h) against its Python twin, the independent reference:
each call in a state that does not allow it, and several parameter errors at once, give the same statuses and
messages (gaps the mutation run of the C plumbing showed: a call allowed in one state was only tried in
another allowed one, and the first of several parameter problems was never an error)."""
import pytest

from ansftsmc.build import build_fmu
from fmi_helpers import Instance

pytestmark = pytest.mark.slow   # a native FMU built

MODEL = "ANSFTSMC"


@pytest.fixture(scope="module")
def twins(tmp_path_factory, lean_build):
    directory = tmp_path_factory.mktemp("native_rules")
    native = build_fmu(MODEL, directory, force=True, log=lambda *_: None, native=True)
    return lean_build(MODEL) / f"{MODEL}.fmu", native


def messages_of(path, calls):
    instance = Instance(path, setup=False)
    try:
        statuses = [call(instance) for call in calls]
        return statuses, [(level, text.split("\n")[0]) for level, text in instance.messages]
    finally:
        instance.free()


def setup(i):
    return i.status("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)


def enter(i):
    return i.status("fmi2EnterInitializationMode")


def exit_(i):
    return i.status("fmi2ExitInitializationMode")


def step(i):
    return i.do_step(0.0, 1e-3)


def terminate(i):
    return i.status("fmi2Terminate")


def reset(i):
    return i.status("fmi2Reset")


CALLS = {"setup": setup, "enter": enter, "exit": exit_, "step": step, "terminate": terminate}
#: the calls that bring a fresh instance into each state
STATES = {"instantiated": [], "initialization": [setup, enter], "step": [setup, enter, exit_],
          "terminated": [setup, enter, exit_, terminate]}


@pytest.mark.parametrize("state", list(STATES))
@pytest.mark.parametrize("call", list(CALLS))
def test_each_call_in_each_state_is_answered_as_by_the_python_fmu(twins, state, call):
    # every call in every state, then a reset and the way to step mode again: the refusals name the state
    # and the states the call is allowed in, or the call goes on, alike
    calls = [*STATES[state], CALLS[call], reset, setup, enter, exit_, step]
    python, native = (messages_of(path, calls) for path in twins)
    assert native == python


@pytest.mark.parametrize("reals, integers", [
    ({"gamma": 1.5, "b_hat_start[2]": -1.0}, {}),                   # two errors, the first an error
    ({"gamma": 1.5, "k1": 7.0, "b_hat_start[2]": -1.0}, {}),        # an error, a warning, an error
    ({"gamma": 1.5}, {"switching": 3}),                             # a range and an enumeration
    ({"b_hat_start[2]": -1.0, "k1": 7.0}, {"switching": 0}),
])
def test_several_parameter_problems_are_reported_as_by_the_python_fmu(twins, reals, integers):
    calls = [setup, enter, lambda i: i.set_real(reals), lambda i: i.set_integer(integers) if integers else 0,
             exit_, step, reset, setup, enter, exit_]
    python, native = (messages_of(path, calls) for path in twins)
    assert native == python
    assert sum(level == "Error" for level, _ in python[1]) >= 2, python[1]


def values_of(path, integers, booleans):
    """Every variable read by its type's get call after initialisation with ``integers`` and ``booleans`` set,
    then a read that fails (an unknown value reference after a known one): statuses and the arrays as written."""
    import ctypes
    instance = Instance(path, setup=False)
    try:
        out = [setup(instance), enter(instance), instance.set_integer(integers), instance.set_boolean(booleans),
               exit_(instance), step(instance)]
        variables = instance.component.description.modelVariables
        for call, types, ctype in (("fmi2GetReal", ("Real",), ctypes.c_double),
                                   ("fmi2GetInteger", ("Integer", "Enumeration"), ctypes.c_int),
                                   ("fmi2GetBoolean", ("Boolean",), ctypes.c_int)):
            refs = [v.valueReference for v in variables if v.type in types]
            for vr in (refs, refs[:1] + [99999]):
                values = (ctype * len(vr))()
                out.append((call, instance.status(call, (ctypes.c_uint32 * len(vr))(*vr), len(vr), values),
                            [repr(x) for x in values]))
        return out, [(level, text.split("\n")[0]) for level, text in instance.messages]
    finally:
        instance.free()


@pytest.mark.parametrize("integers, booleans", [({"switching": 2}, {"limit_torque": True}),
                                                ({"switching": 1}, {"limit_torque": False})])
def test_every_value_read_by_its_type_is_the_python_fmus_also_when_the_read_fails(twins, integers, booleans):
    # Booleans and integers are read by fmi2GetBoolean and fmi2GetInteger (not only the reals), and a read
    # that fails writes what the Python FMU writes (NaN, 0, false)
    python, native = (values_of(path, integers, booleans) for path in twins)
    assert native == python
    true = any(call == "fmi2GetBoolean" and "1" in values for call, _, values in python[0][6:])
    assert true == any(booleans.values()), "the Boolean set is read back"


def test_null_arrays_are_refused_not_read(twins):
    # a NULL value reference or value array with nvr > 0 (even 1) is the caller's error: refused with a
    # message, the instance in the error state; never dereferenced
    import ctypes
    for call in ("fmi2SetReal", "fmi2GetReal", "fmi2SetInteger", "fmi2GetBoolean"):
        for nvr in (1, 2):
            instance = Instance(twins[1])
            try:
                function = getattr(instance.fmu.dll, call)
                function.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
                values = (ctypes.c_double * 2)()
                assert function(ctypes.c_void_p(instance.fmu.component), None, nvr, values) == 3, (call, nvr)
                assert any("NULL" in text for level, text in instance.messages if level == "Error"), (call, nvr)
                assert instance.do_step(0.0, 1e-3) == 3     # the error state
            finally:
                instance.free()


def test_a_freed_fmu_state_is_set_to_null(twins):
    # FMI 2.0 (2.1.8): fmi2FreeFMUstate "returns a null pointer in argument FMUstate", and a null pointer
    # to it is ignored (a surviving plumbing mutant left the state set). The Python FMU (pythonfmu) leaves
    # it set, so the standard is the reference here, not the twin.
    import ctypes
    instance = Instance(twins[1])
    try:
        state = instance.get_state()
        assert state.value is not None
        assert instance.status("fmi2FreeFMUstate", ctypes.byref(state)) == 0
        assert state.value is None
        assert instance.status("fmi2FreeFMUstate", None) == 0
    finally:
        instance.free()
