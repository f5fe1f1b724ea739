"""Control flow that a tracer can follow: the few data-dependent spots of the models use these, and
:func:`subroutine` marks the functions it writes once.

On plain numbers each is exactly the Python it names (same operations, same order, same bits, same
exceptions).  On a traced value (``fmu_build.native``, which runs the models on symbols to generate
their C) the value's own ``traced_choose`` / ``traced_repeat`` records a select or a loop instead.
"""

#: while the native build traces a model on symbols: its hook for a :func:`subroutine`'s call (set and
#: cleared by fmu_build.native.trace.patched)
subroutine_tracer = None


def traced(x):
    """Whether ``x`` is a traced value (not a number): what ``isinstance(x, float)`` and ``float(x)`` refuse."""
    return getattr(x, "traced_choose", None) is not None


def choose(condition, if_true, if_false):
    """``if_true() if condition else if_false()`` (only the branch taken is evaluated)."""
    traced = getattr(condition, "traced_choose", None)     # any other value: a number (numpy's too)
    if traced is None:
        return if_true() if condition else if_false()
    return traced(if_true, if_false)


def select(condition, if_true, if_false):
    """``if_true if condition else if_false`` (both already computed: a C select, not a fork)."""
    traced = getattr(condition, "traced_select", None)
    if traced is None:
        return if_true if condition else if_false
    return traced(if_true, if_false)


def first(conditions, rows):
    """``(True, row)`` for the first true one of ``conditions`` and its row of ``rows`` (tuples of
    numbers), else ``(False, rows[-1])``: where a model checks many values and reports the first bad
    one.  On traced conditions a chain of selects (one fork of the native build for the check, not
    one per value); every condition is computed, as the loop it replaces computes them while all hold."""
    conditions, rows = list(conditions), [tuple(row) for row in rows]
    if not any(getattr(c, "traced_select", None) is not None for c in conditions):
        for c, row in zip(conditions, rows):
            if c:
                return True, row
        return False, rows[-1]
    found, row = False, rows[-1]
    for c, candidate in zip(reversed(conditions), reversed(rows)):
        found = select(c, True, found)
        row = tuple(select(c, a, b) for a, b in zip(candidate, row))
    return found, row


def repeat(n, body, carry):
    """``for i in range(n): carry = body(i, *carry)``; returns the last ``carry`` (a tuple)."""
    traced = getattr(n, "traced_repeat", None)
    if traced is None:
        for i in range(n):
            carry = body(i, *carry)
        return tuple(carry)
    return traced(body, tuple(carry))


def primitive(outputs):
    """Decorate a function of numbers (and lists of them) that returns ``outputs(*args)`` numbers and
    cannot be traced to straight-line code (a loop with a data-dependent stopping test).

    On plain numbers it is the function itself.  On traced values it is one call of the C runtime
    function ``rt_<name>`` of fmu_build/native/c/native_rt.c, written once to do the same operations
    in the same order (and tested against this Python bit for bit).
    """
    def decorate(function):
        def call(*args):
            traced = _first_traced(args)
            if traced is None:
                return function(*args)
            return traced.traced_primitive(function.__name__, args, outputs(*args))
        call.__name__, call.__doc__, call.__wrapped__ = function.__name__, function.__doc__, function
        return call
    return decorate


def subroutine(function):
    """Decorate a function that the native build writes once as a C function, called where it is called
    (the robot's dynamics at every RK4 stage, a law in the init and the step), instead of copying its
    operations into each caller.  On numbers it is the function itself."""
    def call(*args, **kwargs):
        if subroutine_tracer is None:
            return function(*args, **kwargs)
        return subroutine_tracer(function, args, kwargs)
    call.__name__, call.__doc__, call.__wrapped__ = function.__name__, function.__doc__, function
    return call


def _first_traced(items):
    for x in items:
        if x.__class__ in (list, tuple):
            x = _first_traced(x)
            if x is not None:
                return x
        elif getattr(x, "traced_primitive", None) is not None:
            return x
    return None
