"""The tracer and its C (fmu_build/native): traced functions compiled and run through ctypes give the bits
Python gives (struct.pack, not a tolerance) on random and special inputs, and the same exceptions."""
import builtins
import ctypes
import math
import random
import struct
import sys

import pytest

from fmu_build.native.compiler import C_DIR, compile_shared
from fmu_build.native.kernel import c_function, trace_function
from fmu_build.native.trace import EXCEPTIONS, BuildError
from fmu_common.traceable import choose, first, primitive, repeat, select
from fmu_controller.ansftsmc import law
from fmu_controller.sliding_mode import sig
from fmu_plant.two_link_arm.dynamics import NOMINAL_ARM, TRUE_ARM, ArmConstants, mass_matrix_and_bias
from fmu_plant.two_link_arm.integration import integrate_held_torque

SPECIAL = [0.0, -0.0, 1.0, -1.0, math.inf, -math.inf, math.nan, 5e-324, -5e-324, 1e308, -1e308, 0.5, 2.0, 3.0,
           1e-300, 710.0, -710.0]


def compiled(function, n_inputs, tmp_path, name="f", modules=()):
    """``function`` traced and compiled (with the C runtime); a Python callable running its C."""
    source = tmp_path / f"{name}.c"
    source.write_text('#include <math.h>\n#include "native_rt.h"\n'
                      + c_function(name, trace_function(function, n_inputs, modules)))
    library = ctypes.CDLL(str(compile_shared([source, C_DIR / "native_rt.c"], tmp_path / f"{name}.so", [C_DIR])))
    entry = getattr(library, name)
    entry.restype = ctypes.c_int

    def run(*args):
        inputs, outputs = (ctypes.c_double * n_inputs)(*args), (ctypes.c_double * 64)()
        raised = ctypes.create_string_buffer(4096 + 16)    # an RtText
        code = entry(inputs, outputs, raised)
        return code, (raised.value.decode() if code == -2 else list(outputs))
    return run


def bits(x):
    """The bits of x; every NaN alike: IEEE 754 leaves a NaN's sign and payload to the implementation, and
    compilers (CPython's build too) may swap the operands of a commutative operation."""
    x = float(x)
    return b"nan" if math.isnan(x) else struct.pack("<d", x)


def python_result(function, args):
    try:
        result = function(*args)
    except (ArithmeticError, ValueError, TypeError) as exc:
        return "raises " + repr(exc)
    result = result if isinstance(result, (tuple, list)) else (result,)
    if any(isinstance(x, complex) for x in result):   # the native FMU reports a complex power as an error
        return "raises " + EXCEPTIONS[8]
    return [bits(x) for x in result]


def c_result(run, args, n_outputs):
    code, outputs = run(*args)
    if code == -2:
        return "raises " + outputs
    if code:
        return "raises " + EXCEPTIONS[code]
    return [bits(x) for x in outputs[:n_outputs]]


def inputs(n, count, seed):
    rng = random.Random(seed)
    cases = [[rng.choice(SPECIAL) for _ in range(n)] for _ in range(count // 4)]
    cases += [[rng.uniform(-3, 3) for _ in range(n)] for _ in range(count // 2)]
    cases += [[struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))[0] for _ in range(n)]
              for _ in range(count // 4)]
    return cases


def check(function, n_inputs, tmp_path, count=4000, seed=1):
    run = compiled(function, n_inputs, tmp_path)
    n_outputs = None
    compared = raised = 0
    for args in inputs(n_inputs, count, seed):
        expected = python_result(function, args)
        if n_outputs is None and not isinstance(expected, str):
            n_outputs = len(expected)
        got = c_result(run, args, n_outputs or 64)
        assert got == expected, (args, got, expected)
        compared += 1
        raised += isinstance(expected, str)
    return compared, raised


def arithmetic(x, y, z):
    a = x * y + z - 1.0
    b = (x - y) / (z * 0.5 + 1e-3)
    c = -a * 0.0 + b * 1.0 + 0.0     # not identities for -0.0, inf, nan: must be nodes
    return a, b, c, abs(x - z), 3.0 - x, 2.0 / y


def powers_and_math(x, y, z):
    return (sig(x, 0.6), sig(y, 5.0 / 3.0), abs(x) ** y, x ** 2.0, math.tanh(x / 3.0), math.exp(y),
            math.sqrt(z), math.cos(x), math.sin(y), math.copysign(z, x), x ** y)


def selects_and_forks(x, y, z):
    p = abs(z) ** 0.4
    s = choose(p, lambda: z / p * 0.5, lambda: 0.0)
    sw = (x > 0.0) - (x < 0.0)
    if x > y:
        w = max(x, -2.0) - min(y, z)
    else:
        w = min(max(z, -1.0), 1.0) * 2.0
    finite = all(v - v == 0.0 for v in (x, y, z))
    return s, sw * y, w, 1.0 if finite else -1.0, sum([x, y, z]), max(1, math.ceil(abs(y) * 3.0 - 1e-9))


def loop(x, y, z):
    n = max(1, math.ceil(abs(z) * 4.0 - 1e-9))
    step = y / n
    return repeat(n, lambda i, a, b: (a + step * b, b - step * a + i * 1e-3), (x, 1.0))


def caught_overflow(x, y, z):
    """A try of the model's own: the OverflowError of a power (also in a choose() branch, and of exp) goes to
    the first except, a ZeroDivisionError (0.0 ** -y, 1 / 0) to the second."""
    try:
        p = abs(x) ** y
        q = choose(z > 0.0, lambda: z ** y, lambda: math.exp(-z))
        r = 1.0 / (p - q) if p > 1.0 else p
    except OverflowError:
        return -1.0, 0.0, x
    except ZeroDivisionError:    # of the division only: the power's comes first and is caught here too
        return -2.0, y, 0.0
    return p, q, r


def caught_inside_a_branch(x, y, z):
    """A try of the model's own inside an if: found at any depth of the function's body."""
    if z > 0.0:
        try:
            return abs(x) ** y, 1.0
        except OverflowError:
            return -1.0, 0.0
    return x, y


def checked_root(y):
    if y > 9.0:
        raise ValueError(f"{y!r} is too large")
    return math.sqrt(y)


def checks_in_loops_and_branches(x, y, z):
    """A check inside a repeat() body (its raise leaves the loop, naming the step), one inside a choose()
    branch (only where the branch is taken), the first of several checks that fails (traceable.first) and
    a select."""
    n = max(1, math.ceil(min(abs(z), 3.0) * 3.0 - 1e-9))     # at most 9 steps (ceil of nan raises)

    def body(i, a):
        a = a * 1.5 + y
        if abs(a) > 50.0:
            raise ValueError(f"the sum left its range at step {i}: {a!r}")
        return (a,)
    (a,) = repeat(n, body, (x,))
    b = choose(y > 0.0, lambda: checked_root(y), lambda: -y)
    bad, (k, v) = first([x > 2.0, y > 2.5, z > 2.8], [(0, x), (1, y), (2, z)])
    if bad:
        raise ValueError(f"input {k} is {v!r}, above its bound")
    return a, b, select(x > y, x, y)



def infinities_and_classes(x, y, z):
    """math.inf as a constant; isfinite, isinf and isnan as conditions and as a select's; a Boolean and a
    .6g in a message."""
    a = x * math.inf if math.isfinite(x) else y - math.inf
    b = select(math.isinf(y), -math.inf, y)
    c = 1.0 if math.isnan(z) else z
    d = math.copysign(2.0, x)            # a number's magnitude, a traced sign
    if z > 2.5:
        raise ValueError(f"z = {z:.6g} is above its bound; infinite: {math.isinf(z)}")
    return a, b, c, d


def a_loop_read_only_where_it_fails(x, y, z):
    """A repeat() whose results are unused: only its failing step's message reads its values."""
    n = max(1, math.ceil(min(abs(z), 3.0) * 3.0 - 1e-9))

    def body(i, a):
        a = a * 1.5 + y
        if abs(a) > 50.0:
            raise ValueError(f"left its range at step {i}: {a!r}")
        return (a,)
    repeat(n, body, (x,))
    return (x + y,)

@pytest.mark.parametrize("function", [arithmetic, powers_and_math, selects_and_forks, caught_overflow,
                                      checks_in_loops_and_branches,
                                      infinities_and_classes, a_loop_read_only_where_it_fails,
                                      caught_inside_a_branch])
def test_traced_functions_give_pythons_bits_and_exceptions_in_c(function, tmp_path):
    compared, raised = check(function, 3, tmp_path)
    assert compared == 4000
    if function in (powers_and_math, selects_and_forks, checks_in_loops_and_branches, infinities_and_classes,
                    a_loop_read_only_where_it_fails):
        assert 0 < raised < compared      # the exceptions are compared too, not only the values


def test_a_traced_loop_gives_pythons_bits(tmp_path):
    run = compiled(loop, 3, tmp_path)
    rng = random.Random(7)
    for _ in range(500):
        args = [rng.uniform(-2, 2), rng.uniform(-1, 1), rng.uniform(0, 30)]
        assert c_result(run, args, 2) == python_result(loop, args), args


def test_the_laws_and_the_arm_give_pythons_bits(tmp_path):
    gains, nominal, true = law.Gains(), ArmConstants.of(NOMINAL_ARM), ArmConstants.of(TRUE_ARM)

    def torque(q1, q2, dq1, dq2, r1, r2, b1, b2, b3, function):
        M0, bias0 = mass_matrix_and_bias([q1, q2], [dq1, dq2], nominal)
        out = law.control_torque([q1, q2], [dq1, dq2], [r1, r2], [0.1, -0.2], [0.3, 0.4], [b1, b2, b3], gains, M0,
                                 bias0, function, 1.0)
        return [*out.tau, *out.S, out.hs_norm, *out.phi]

    def arm(t, q1, q2, dq1, dq2, tau1, tau2, h):
        return integrate_held_torque(t, [q1, q2, dq1, dq2], h, (tau1, tau2), true, True, 5e-4)

    rng = random.Random(3)
    for function in (law.SIGN, law.TANH):
        f = lambda *a, function=function: torque(*a, function)   # noqa: E731
        run = compiled(f, 9, tmp_path, name=f"law{function}")
        for _ in range(1000):
            args = [rng.uniform(-2, 2) for _ in range(6)] + [rng.uniform(0, 1) for _ in range(3)]
            if rng.random() < 0.2:
                args[rng.randrange(6)] = args[0]   # an error of exactly 0: the selects' other branch
            assert c_result(run, args, 8) == python_result(f, args), args
    run = compiled(arm, 8, tmp_path, name="arm")
    for _ in range(300):
        args = [rng.uniform(0, 10)] + [rng.uniform(-2, 2) for _ in range(4)] + [rng.uniform(-50, 50) for _ in range(2)] \
            + [rng.choice([1e-3, 1e-4, 2.5e-3, 0.0123])]
        assert c_result(run, args, 4) == python_result(arm, args), args


def test_repr_of_floats_in_c_is_pythons(tmp_path):
    source = tmp_path / "repr.c"
    source.write_text('#include <string.h>\n#include "native_rt.h"\n'
                      "void repr_of(double x, char *out) { RtText t; rt_text_init(&t); rt_text_repr(&t, x);"
                      " strcpy(out, t.text); }\n")
    library = ctypes.CDLL(str(compile_shared([source, C_DIR / "native_rt.c"], tmp_path / "repr.so", [C_DIR])))
    library.repr_of.argtypes = [ctypes.c_double, ctypes.c_char_p]
    rng = random.Random(5)
    values = SPECIAL + [1e16, 1e15, 1e-4, 1e-5, 0.1, 1 / 3, 123456789.0, 2.0 ** 60, 2.0 ** -1074, 1.7976931348623157e308]
    values += [struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))[0] for _ in range(20000)]
    values += [rng.uniform(-1e6, 1e6) for _ in range(5000)] + [float(rng.randrange(10 ** 18)) for _ in range(2000)]
    buffer = ctypes.create_string_buffer(64)
    for x in values:
        library.repr_of(x, buffer)
        assert buffer.value.decode() == repr(x), x


def untraceable_format(x):
    return float(f"{x:.3g}" == "1")


def untraceable_float(x):
    return float(x) + 1.0


def untraceable_atan(x):
    return math.atan(x)


def untraceable_range(x):
    total = 0.0
    for i in range(math.ceil(x)):
        total += i
    return total


def untraceable_branch_in_a_loop(x):
    return repeat(max(1, math.ceil(abs(x))), lambda i, a: (a + 1.0 if a > 0.0 else a - 1.0,), (x,))[0]


@pytest.mark.parametrize("function, what", [(untraceable_format, "the format '.3g'"),
                                            (untraceable_float, "float() of a traced value"),
                                            (untraceable_atan, "math.atan"),
                                            (untraceable_range, "a traced value as an integer"),
                                            (untraceable_branch_in_a_loop, "a data-dependent branch inside a repeat() body")])
def test_what_cannot_be_traced_is_a_build_error_naming_the_line(function, what, tmp_path):
    with pytest.raises(BuildError) as error:
        c_function("f", trace_function(function, 1))
    line = function.__code__.co_firstlineno + {untraceable_format: 1, untraceable_range: 2}.get(function, 1)
    assert f"test_native_fmu_trace.py:{line}: {what}" in str(error.value)



def test_a_function_doing_other_operations_on_a_rerun_is_refused(tmp_path):
    runs = []

    def nondeterministic(x, y):   # the tracer runs it once per path: here each run computes something else
        runs.append(None)
        a = x + y if len(runs) % 2 else x * y
        return (a,) if y > 0.0 else (a + 1.0,)

    with pytest.raises(RuntimeError, match="did not do the same operations on two runs with the same decisions"):
        c_function("f", trace_function(nondeterministic, 2))
    assert len(runs) == 2

def test_a_primitive_given_other_than_numbers_is_a_build_error():
    @primitive(lambda values, label: 1)
    def labelled_sum(values, label):
        return (values[0] + values[1],)

    with pytest.raises(BuildError, match=r"an argument str of the primitive labelled_sum\(\) is outside the subset"):
        trace_function(lambda x: labelled_sum([x, x], "a label"), 1)

def test_an_exception_of_the_models_code_on_no_raise_line_is_a_build_error():
    def past_the_end(x):
        values = [x]
        return values[1]   # an IndexError, not a raise the native FMU could report as the Python one does

    with pytest.raises(BuildError, match=r"test_native_fmu_trace.py:\d+: the traced code raised IndexError\("):
        trace_function(past_the_end, 1)

def test_a_sum_of_traced_values_is_refused_on_python_3_12(monkeypatch):
    # 3.12's sum() of floats is compensated (not a left fold): the C would not be its bits
    monkeypatch.setattr(sys, "version_info", (3, 12, 0, "final", 0))
    with pytest.raises(BuildError, match=r"sum\(\) of floats on Python >= 3.12 \(compensated there; write a left fold\)"):
        trace_function(lambda x: sum([x, 1.0, x]), 1)


#: the builtins the tracer replaces while it runs, as this module found them (before any test traced)
UNTRACED_BUILTINS = {name: getattr(builtins, name) for name in ("min", "max", "all", "any", "sum")}


def test_tracing_leaves_the_builtins_and_math_as_they_were():
    trace_function(lambda x: min(x, 1.0) + max(x, 0.0) + sum([x, x]) + math.exp(x), 1)
    assert {name: getattr(builtins, name) for name in UNTRACED_BUILTINS} == UNTRACED_BUILTINS
    assert law.math is math

def eighty_checks(x):
    for k in range(80):   # 80 paths ending in an error and one going on: the errors count apart
        if x > k:
            raise ValueError(f"x = {x!r} is above {k}")
    return (x,)


def seven_branches(x):
    y = x
    for k in range(7):    # 2**7 paths that go on
        y = y + 1.0 if x > k else y - 1.0
    return (y,)


def test_paths_are_limited_to_64_going_on_and_16_times_that_ending_in_an_error(tmp_path):
    compared, raised = check(eighty_checks, 1, tmp_path, count=400)
    assert compared == 400 and 0 < raised < compared
    with pytest.raises(BuildError, match=r"^more than 64 paths \(or 1024 ending with an error\) through the traced"
                                         r" code; its data-dependent branches are at test_native_fmu_trace.py:\d+"):
        trace_function(seven_branches, 1)

def never_a_number():
    raise ValueError("never a number")


def test_a_branch_that_raises_whatever_the_values_is_a_build_error():
    # Python raises only where the branch runs; the C computes both sides of a select
    with pytest.raises(BuildError, match=r"ValueError\('never a number'\) raised in .* whatever the values"
                                         r" \(raise it after an if\)"):
        trace_function(lambda x: choose(x > 0.0, never_a_number, lambda: x), 1)

def test_a_traced_function_that_returns_other_than_numbers_is_a_build_error():
    with pytest.raises(BuildError, match="a traced function that does not return numbers is outside the subset"):
        trace_function(lambda x: (x, "a text"), 1)

def symmetric_matrices(seed, count):
    """Symmetric matrices of 1..7 rows: random, nearly diagonal, repeated eigenvalues, zeros, wide magnitudes."""
    import numpy as np

    rng = np.random.default_rng(seed)
    found = [[[0.0]], [[-0.0]], [[0.0, 0.0], [0.0, 0.0]], [[1.0, 0.0], [0.0, 1.0]], [[2.0, 1e-300], [1e-300, 2.0]],
             [[1.0, 5e-324], [5e-324, -1.0]], [[0.0, 1.0], [1.0, 0.0]], [[1e300, 1e300], [1e300, 1e300]],
             [[-0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -0.0]]]
    for k in range(count):
        n = int(rng.integers(1, 8))
        kind = k % 6
        if kind == 0:
            a = rng.uniform(-5, 5, (n, n))
        elif kind == 1:   # nearly diagonal: off-diagonal entries at, below and above the stopping test
            a = np.diag(rng.uniform(-3, 3, n)) + rng.uniform(-1, 1, (n, n)) * 10.0 ** rng.integers(-20, -8)
        elif kind == 2:   # repeated eigenvalues
            q, _ = np.linalg.qr(rng.normal(size=(n, n)))
            values = rng.choice([-1.0, 0.0, 2.0], n)
            a = q @ np.diag(values) @ q.T
        elif kind == 3:   # zero rows and columns
            a = rng.uniform(-2, 2, (n, n))
            zero = rng.integers(0, n)
            a[zero, :] = 0.0
            a[:, zero] = 0.0
        elif kind == 4:   # wide magnitudes
            a = rng.uniform(-1, 1, (n, n)) * 10.0 ** rng.integers(-150, 150, (n, n))
        else:             # small integers: exact ties
            a = rng.integers(-2, 3, (n, n)).astype(float)
        found.append(np.triu(a) + np.triu(a, 1).T)
    return [[[float(x) for x in row] for row in np.asarray(a)] for a in found]


def test_the_c_runtimes_jacobi_is_the_pythons_bit_for_bit_and_numpys_to_a_tolerance(tmp_path):
    import numpy as np
    from fmu_common import linalg

    library = ctypes.CDLL(str(compile_shared([C_DIR / "native_rt.c"], tmp_path / "rt.so", [C_DIR])))
    library.rt_jacobi_eigenvalues.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_double),
                                              ctypes.POINTER(ctypes.c_double)]
    compared = unconverged = 0
    for a in symmetric_matrices(2, 6000):
        n = len(a)
        m = [[0.5 * (a[i][j] + a[j][i]) for j in range(n)] for i in range(n)]
        norm = math.sqrt(sum(x * x for row in m for x in row))
        tiny = 1e-300 + norm * 1e-17
        for sweeps in (60, 1, 0):
            expected = linalg.jacobi_eigenvalues(m, tiny, sweeps)
            flat = [x for row in m for x in row] + [tiny, float(sweeps)]
            inputs, out = (ctypes.c_double * len(flat))(*flat), (ctypes.c_double * (n + 1))()
            library.rt_jacobi_eigenvalues(len(flat), inputs, out)
            assert [bits(x) for x in out] == [bits(x) for x in expected], (a, sweeps)
            compared += 1
            unconverged += expected[-1] == 0.0
        if norm < 1e300:   # the independent reference
            reference = np.linalg.eigvalsh(np.array(a))
            scale = max(1e-300, float(np.max(np.abs(reference))))
            assert np.max(np.abs(np.array(linalg.symmetric_eigenvalues(a)) - reference)) <= 1e-13 * scale, a
    assert compared == 3 * 6009 and 0 < unconverged < compared


def eigenvalues_of_2(a, b, c, d):
    return linalg_module().symmetric_eigenvalues([[a, b], [c, d]])


def eigenvalues_of_3(*a):
    return linalg_module().symmetric_eigenvalues([list(a[0:3]), list(a[3:6]), list(a[6:9])])


def spectral_norm_of_2x3(*a):
    return linalg_module().spectral_norm([list(a[0:3]), list(a[3:6])])


def inverse_of_3(*a):
    return [x for row in linalg_module().inverse_spd([list(a[0:3]), list(a[3:6]), list(a[6:9])]) for x in row]


def linalg_module():
    from fmu_common import linalg
    return linalg


@pytest.mark.parametrize("function, n, kinds", [(eigenvalues_of_2, 4, 2), (eigenvalues_of_3, 9, 2),
                                                (spectral_norm_of_2x3, 6, 1), (inverse_of_3, 9, 3)])
def test_a_primitive_and_the_models_own_exceptions_traced_give_pythons_bits_and_messages(function, n, kinds, tmp_path):
    """symmetric_eigenvalues calls the C runtime's Jacobi; the paths that raise ValueError (not symmetric, not
    finite, not positive definite) end with its message."""
    run = compiled(function, n, tmp_path)
    rng = random.Random(4)
    messages = set()
    cases = [list(x for row in a for x in row) for a in symmetric_matrices(9, 3000) if len(a) ** 2 == n]
    cases += [[rng.uniform(-2, 2) for _ in range(n)] for _ in range(500)]     # mostly not symmetric
    cases += [[rng.choice(SPECIAL) for _ in range(n)] for _ in range(500)]
    for k in range(300):   # positive definite; some entries perturbed just beyond the symmetry tolerance
        g = [[rng.uniform(-1, 1) for _ in range(3)] for _ in range(3)]
        a = [[sum(g[i][k] * g[j][k] for k in range(3)) + (3.0 if i == j else 0.0) for j in range(3)] for i in range(3)]
        a[0][1] *= 1.0 + rng.choice([0.0, 1e-11, 1e-9])
        cases.append([x for row in a for x in row][:n] + [0.5] * (n - 9))
    for args in cases:
        expected = python_result(function, args)
        assert c_result(run, args, len(expected)) == expected, args
        if isinstance(expected, str):
            messages.add(expected.split(":")[0][:40])
    assert len(messages) == kinds, messages   # every kind of the model's own exception was met


@pytest.mark.parametrize("controller", ["NSTSMC", "NSFTSMC"])
def test_six_joint_laws_with_their_linear_algebra_give_pythons_bits(controller, tmp_path):
    """A URDF robot's law: 6 x 6 nominal M0 (its checks fork once per entry and end with linalg's ValueError)."""
    from fmu_controller.nsftsmc.law import NSFTSMCGains, control_torque as nsftsmc
    from fmu_controller.nstsmc.law import NSTSMCGains, control_torque as nstsmc

    n = 6

    def law(*a):
        q, dq, q_ref, dq_ref, ddq_ref = (list(a[k * n:(k + 1) * n]) for k in range(5))
        m = a[5 * n:5 * n + n * n]
        M0 = [[m[i * n + j] if i <= j else m[j * n + i] for j in range(n)] for i in range(n)]
        bias = list(a[5 * n + n * n:])
        if controller == "NSTSMC":
            return nstsmc(q, dq, q_ref, dq_ref, ddq_ref, NSTSMCGains(C1=(2.5,) * n), M0, bias)[0]
        return nsftsmc(q, dq, q_ref, dq_ref, ddq_ref, NSFTSMCGains(Gamma1=(2.0,) * n, Gamma2=(5.0 / 3.0,) * n), M0,
                       bias)[0]

    run = compiled(law, 5 * n + n * n + n, tmp_path)
    rng = random.Random(8)
    raised = 0
    for k in range(400):
        g = [[rng.uniform(-1, 1) for _ in range(n)] for _ in range(n)]
        M0 = [[sum(g[i][t] * g[j][t] for t in range(n)) + (0.5 if i == j else 0.0) for j in range(n)] for i in range(n)]
        args = [rng.uniform(-2, 2) for _ in range(5 * n)] + [x for row in M0 for x in row] + \
            [rng.uniform(-5, 5) for _ in range(n)]
        if k % 10 == 0:
            args[5 * n + rng.randrange(n * n)] = rng.choice([math.inf, math.nan, 1e308])
        if k % 10 == 1:
            args[5 * n + rng.randrange(n) * (n + 1)] = -1.0     # not positive definite (NSTSMC's Cholesky)
        expected = python_result(law, args)
        raised += isinstance(expected, str)
        assert c_result(run, args, n) == expected, args
    assert raised >= 15   # the non-finite entries (and for NSTSMC the non-positive-definite M0)


def test_a_urdf_robots_generated_dynamics_give_pythons_bits(tmp_path):
    """The UR5's generated straight-line dynamics (fmu_plant/robot_arm/codegen.py; ``from math import cos, sin``)
    on traced q, q', tau and parameters p: forward dynamics (ok false where M(q) is singular) and M, bias."""
    import sys
    import types

    from ansftsmc.robots import _load, shipped_urdf
    from fmu_plant.robot_arm import generated
    from fmu_plant.robot_arm.codegen import generate

    model = _load(shipped_urdf("ur5"))
    module = types.ModuleType("ur5_generated_dynamics_under_test")
    exec(compile(generate(model, "ur5.urdf"), module.__name__, "exec"), module.__dict__)
    sys.modules[module.__name__] = module
    try:
        n, p = model.n, generated.parameter_values(model)

        def flat(x):
            return [y for item in x for y in flat(item)] if isinstance(x, (list, tuple)) else [x]

        def forward(*a):
            ok, ddq = module.forward_dynamics(list(a[:n]), list(a[n:2 * n]), list(a[2 * n:3 * n]), list(a[3 * n:]))
            return [ok, *ddq]

        def mass_and_bias(*a):
            return flat(module.mass_matrix_and_bias(list(a[:n]), list(a[n:2 * n]), list(a[2 * n:])))

        rng = random.Random(6)
        for function, k in ((forward, 3 * n), (mass_and_bias, 2 * n)):
            run = compiled(function, k + len(p), tmp_path, name=function.__name__, modules=(module,))
            for case in range(300):
                args = [rng.uniform(-3, 3) for _ in range(k)] + [x * rng.uniform(0.5, 1.5) for x in p]
                if case % 50 == 0:
                    args[k + rng.randrange(len(p))] = 0.0      # a massless body: singular pivots may follow
                expected = python_result(function, args)
                assert c_result(run, args, len(expected)) == expected, args
    finally:
        del sys.modules[module.__name__]
