"""Run a model's own Python on symbols and record every IEEE-754 operation it does, in its order.

A :class:`Sym` stands for a double (kind ``"f"``), an integer held exactly in a double (``"i"``: a
``math.ceil``, a loop index, ``True - False``) or a truth value (``"b"``: a comparison).  Each
operation on a symbol records one node; operations on Python numbers only are done by Python (what
the model would compute anyway).  Nothing is simplified: ``x * 1.0`` and ``x + 0.0`` are nodes.

Supported subset (anything else is a :class:`BuildError` naming the model's file and line):
  * ``+ - * / **`` and unary ``- +``, ``abs``; ``< <= > >= == !=``; float/int mixing as Python does;
  * ``math.exp tanh sqrt cos sin copysign fabs isfinite isnan isinf ceil floor`` and its constants;
  * ``min``/``max`` (a select, with Python's order of comparison), ``all``/``any`` (a conjunction),
    ``sum`` (a left fold: CPython <= 3.11's float sum; refused on 3.12+, which compensates);
  * ``fmu_common.traceable.choose`` (a select; the branch not taken cannot raise), ``select`` (of two
    values already computed), ``first`` (the first of many checks that fails, as selects) and
    ``repeat`` (a C loop over one traced body);
  * ``bool()`` of a symbol anywhere else (``if``, ``not``, ``and``): a fork -- both outcomes are
    traced by running the model again (:func:`explore`) and become a C ``if``.  Inside a ``repeat()``
    body or a ``choose()`` branch a fork must be a check: one of its sides ends the call with an error
    (a raise, the model's ``fail``), in C an ``if`` that leaves from inside the loop;
  * ``repr``/``str``/``f"{x}"``/``f"{x!r}"`` of a symbol in a message: formatted at run time as Python does;
  * the model's ``self.log(message, status)`` (a warning, say): logged where Python logs it;
  * a ``try``/``except`` of the model's around operations that can raise (``except OverflowError``):
    a fork on whether the operation raised, the except's path raising it in Python;
  * a ``raise`` of the model's own (after a fork, e.g. ``if not math.isfinite(x): raise ValueError(...)``):
    that path ends with the exception, reported as FmuSlave reports it (``"<call> failed: <repr>"``);
  * ``fmu_common.traceable.subroutine`` functions: traced in place between markers, written as one C
    function that every call doing the same operations calls (:mod:`fmu_build.native.outline`);
  * ``fmu_common.traceable.primitive`` functions (what has a data-dependent loop, e.g. the Jacobi
    eigenvalue sweeps): one call of the C runtime's ``rt_<name>`` (``c/native_rt.c``), written once
    to do the Python's operations in its order.
Where Python raises (division by zero, ``math`` domain and range errors, ``0.0 ** -1``, a power
that overflows, ``ceil`` of inf/nan), the node records it and the C reports the same exception.
"""
import ast
import bisect
import builtins
import gc
import linecache
import math
import os
import re
import sys
import sysconfig
import types

from fmu_build.errors import BuildError  # noqa: F401  (raised here, imported from here by the backend)

_HERE = os.path.dirname(os.path.abspath(__file__))
_TRACEABLE = os.path.join("fmu_common", "traceable.py")
#: Python exceptions the C reports, by code (first one raised wins, as in Python)
EXCEPTIONS = {
    1: "ZeroDivisionError('float division by zero')",
    2: "ZeroDivisionError('0.0 cannot be raised to a negative power')",
    3: "OverflowError(34, 'Numerical result out of range')",
    4: "ValueError('math domain error')",
    5: "OverflowError('math range error')",
    6: "OverflowError('cannot convert float infinity to integer')",
    7: "ValueError('cannot convert float NaN to integer')",
    8: "TypeError('a negative number raised to a fractional power is complex in Python')",
}

#: the Python exception of each code, and the codes each operation can raise
EXCEPTION_TYPES = {1: ZeroDivisionError, 2: ZeroDivisionError, 3: OverflowError, 4: ValueError, 5: OverflowError,
                   6: OverflowError, 7: ValueError, 8: TypeError}
RAISES = {"/": (1,), "**": (2, 3, 8), "exp": (4, 5), "tanh": (4,), "sqrt": (4,), "cos": (4,), "sin": (4,),
          "ceil": (6, 7), "floor": (6, 7)}
_FUNCTIONS = (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)
_TRIES = {}


def _tries_of(code):
    """[(first line, last line of its body, handlers)] of the try statements of the function of ``code``."""
    key = (code.co_filename, code.co_firstlineno, code.co_name)
    if key not in _TRIES:
        found = []
        try:
            with open(code.co_filename, encoding="utf-8") as file:
                tree = ast.parse(file.read())
        except (OSError, SyntaxError):
            tree = None
        function = None
        for node in ast.walk(tree) if tree is not None else ():
            if isinstance(node, _FUNCTIONS) and getattr(node, "name", "<lambda>") == code.co_name and \
                    min([node.lineno] + [d.lineno for d in getattr(node, "decorator_list", ())]) == code.co_firstlineno:
                function = node

        def visit(node):
            for child in ast.iter_child_nodes(node):
                if isinstance(child, _FUNCTIONS):
                    continue    # its tries are its own frame's
                if isinstance(child, ast.Try) and child.body:
                    found.append((child.body[0].lineno, child.body[-1].end_lineno, child.handlers))
                visit(child)
        if function is not None and not isinstance(function, ast.Lambda):
            visit(function)
        _TRIES[key] = sorted(found, key=lambda t: -t[0])   # innermost first
    return _TRIES[key]


_FILES = {}
_LIBRARY = []


def _library():
    """The folders of Python's own library and of the installed packages."""
    if not _LIBRARY:
        _LIBRARY.append({os.path.abspath(sysconfig.get_paths()[key]) for key in ("stdlib", "platstdlib", "purelib", "platlib")})
    return _LIBRARY[0]


def _file(code):
    """(absolute file name, whether it is the tracer's or traceable.py, whether it is the tracer's
    outside trace.py) of a code object (cached: the tracer asks at every operation)."""
    found = _FILES.get(code)
    if found is None:
        name = os.path.abspath(code.co_filename)
        found = _FILES[code] = (name, name.startswith(_HERE) or name.endswith(_TRACEABLE),
                                name.startswith(_HERE) and os.path.basename(name) != "trace.py")
    return found


def _catches(exception_type):
    """Whether a try of the model's code around the running operation catches ``exception_type``."""
    frame, inside = sys._getframe(1), False
    while frame is not None:
        name, ours, entry = _file(frame.f_code)
        if inside and entry:
            return False     # the tracer's entry that called the model: no try of the model above it
        if not ours:
            inside = True
            tries = _tries_of(frame.f_code)
            for first, last, handlers in tries:
                if not first <= frame.f_lineno <= last:
                    continue
                for handler in handlers:
                    if handler.type is None:
                        return True
                    caught = eval(compile(ast.Expression(handler.type), name, "eval"), frame.f_globals, frame.f_locals)
                    caught = caught if isinstance(caught, tuple) else (caught,)
                    if any(issubclass(exception_type, c) for c in caught):
                        return True
        frame = frame.f_back
    return False


def source_name(path, module):
    """The file ``path`` of ``module`` (its dotted name) as its place in the source tree
    (``fmu_controller/ansftsmc/law.py``): what the generated code and messages say, the same from
    whatever folder a build runs."""
    base = os.path.basename(path)
    parts = (module or "").split(".")
    if not module or module == "__main__":
        return base
    return "/".join(parts + [base] if base == "__init__.py" else parts[:-1] + [base])


def site():
    """``file:line`` of the innermost frame outside this package (the model's code that was running)."""
    frame = sys._getframe(1)
    while frame is not None:
        name, ours, _ = _file(frame.f_code)
        if not ours:
            return f"{source_name(name, frame.f_globals.get('__name__'))}:{frame.f_lineno}"
        frame = frame.f_back
    return "(unknown)"


def unsupported(what):
    raise BuildError(f"{site()}: {what} is outside the subset the native build supports (fmu_build/native/trace.py)")


def _kind(x):
    if isinstance(x, Sym):
        return x.kind
    if isinstance(x, (bool, int)):
        return "i"
    if isinstance(x, float):
        return "f"
    return None


def _number(x):
    return isinstance(x, Sym) or (isinstance(x, (int, float)) and not isinstance(x, bool)) or isinstance(x, bool)


class Loop:
    """A C loop: ``for (index = 0; index < n; index++)`` over ``block``, carrying ``phis``; ``results``
    is None where the path left the loop from its body (a check that ended the call with an error)."""

    def __init__(self, n, inits, phis, index, block, results):
        self.n, self.inits, self.phis, self.index, self.block, self.results = n, inits, phis, index, block, results


class LoopStart:
    """Where a path's :attr:`Trace.stream` enters ``loop``'s body (its C ``for``)."""

    def __init__(self, loop):
        self.loop = loop


class LoopEnd:
    """Where a path's :attr:`Trace.stream` leaves ``loop``'s body having run it to its end."""

    def __init__(self, loop):
        self.loop = loop


class CallStart:
    """Where a path's stream enters a call of a ``fmu_common.traceable.subroutine`` (``name``, at ``site``),
    ``count`` nodes into its trace, inside ``level`` other calls; ``has_loop``: a repeat() ran inside it
    (the call is then written in place)."""

    def __init__(self, name, site, count, level):
        self.name, self.site, self.count, self.level, self.has_loop = name, site, count, level, False


class CallEnd:
    """Where the call ``start`` returned, ``count`` nodes into its trace (none where it raised)."""

    def __init__(self, start, count):
        self.start, self.count = start, count


class Sym:
    """A traced value: node ``index`` of its trace, ``op`` applied to ``args``."""

    __slots__ = ("trace", "op", "args", "kind", "index", "guard", "caught")

    def __init__(self, trace, op, args, kind, guard=None):
        self.trace, self.op, self.args, self.kind, self.guard = trace, op, args, kind, guard
        self.caught = ()   # the codes of EXCEPTIONS an enclosing try of the model catches here
        self.index = trace.add(self)

    # ---- arithmetic ------------------------------------------------------------------------
    def _binary(self, op, other, reverse=False):
        if not _number(other):
            return NotImplemented
        a, b = (other, self) if reverse else (self, other)
        kinds = (_kind(a), _kind(b))
        if op == "/":
            return self.trace.make(op, (a, b), "f", raises=True)
        if op == "**":
            if "f" not in kinds:
                unsupported("an integer power of an integer")
            return self.trace.make(op, (a, b), "f", raises=True)
        return self.trace.make(op, (a, b), "f" if "f" in kinds else "i")

    def __add__(self, o): return self._binary("+", o)
    def __radd__(self, o): return self._binary("+", o, True)
    def __sub__(self, o): return self._binary("-", o)
    def __rsub__(self, o): return self._binary("-", o, True)
    def __mul__(self, o): return self._binary("*", o)
    def __rmul__(self, o): return self._binary("*", o, True)
    def __truediv__(self, o): return self._binary("/", o)
    def __rtruediv__(self, o): return self._binary("/", o, True)

    def __pow__(self, o, modulo=None):
        if modulo is not None:
            unsupported("pow() with a modulus")
        return self._binary("**", o)

    def __rpow__(self, o): return self._binary("**", o, True)

    def __neg__(self):
        return self.trace.make("neg", (self,), "i" if self.kind == "b" else self.kind)

    def __pos__(self):
        return self if self.kind != "b" else self.trace.make("+", (0, self), "i")

    def __abs__(self):
        return self.trace.make("fabs", (self,), "i" if self.kind == "b" else self.kind)

    # ---- comparisons -----------------------------------------------------------------------
    def _compare(self, op, other):
        if not _number(other):
            return NotImplemented
        return self.trace.make(op, (self, other), "b")

    def __lt__(self, o): return self._compare("<", o)
    def __le__(self, o): return self._compare("<=", o)
    def __gt__(self, o): return self._compare(">", o)
    def __ge__(self, o): return self._compare(">=", o)
    def __eq__(self, o): return self._compare("==", o)
    def __ne__(self, o): return self._compare("!=", o)

    def __bool__(self):
        return self.trace.decide(self)

    def truth(self):
        """The node that is 1 where Python's ``bool(self)`` is True (nan is true, as in Python)."""
        return self if self.kind == "b" else self.trace.make("!=", (self, 0.0), "b")

    # ---- what cannot be traced -------------------------------------------------------------
    def __float__(self): unsupported("float() of a traced value")
    def __int__(self): unsupported("int() of a traced value")
    def __index__(self): unsupported("a traced value as an integer (range(), an index; use fmu_common.traceable.repeat)")
    def __hash__(self): unsupported("a traced value as a dict key or set member")
    def __round__(self, n=None): unsupported("round() of a traced value")
    def __floordiv__(self, o): unsupported("// on a traced value")
    __rfloordiv__ = __floordiv__
    def __mod__(self, o): unsupported("% on a traced value")
    __rmod__ = __mod__

    # ---- messages --------------------------------------------------------------------------
    def __repr__(self):
        return self.trace.placeholder(self)

    __str__ = __repr__

    def __format__(self, spec):
        if spec and not (self.kind == "f" and spec == ".6g"):   # the inertia checks' (fmu_plant/robot_arm/model.py)
            unsupported(f"the format {spec!r} of a traced value in a message (only {{x}}, {{x!r}} and {{x:.6g}})")
        return self.trace.placeholder(self, spec)

    # ---- fmu_common.traceable hooks --------------------------------------------------------
    def traced_choose(self, if_true, if_false):
        trace = self.trace
        cond = self.truth()
        trace.guards.append((cond, True))
        start = len(trace.decisions)
        try:
            a = if_true()
        except Exception as exc:
            trace.leave(exc, "a choose() branch", start)
        finally:
            trace.guards.pop()
        trace.guards.append((cond, False))
        start = len(trace.decisions)
        try:
            b = if_false()
        except Exception as exc:
            trace.leave(exc, "a choose() branch", start)
        finally:
            trace.guards.pop()
        return trace.select(cond, a, b)

    def traced_select(self, if_true, if_false):
        return self.trace.select(self.truth(), if_true, if_false)

    def traced_primitive(self, name, args, n_outputs):
        flat = []

        def flatten(x):
            if isinstance(x, (list, tuple)):
                for item in x:
                    flatten(item)
            elif _number(x):
                flat.append(x)
            else:
                unsupported(f"an argument {type(x).__name__} of the primitive {name}()")
        flatten(args)
        call = self.trace.make("call", (name, n_outputs, *flat), "f")
        return [self.trace.make("callout", (call, k), "f") for k in range(n_outputs)]

    def traced_repeat(self, body, carry):
        if self.kind != "i":
            unsupported("repeat() with a count that is not an integer")
        return self.trace.loop(self, body, carry)


_PLACEHOLDER = "\x00"


def placeholder_index(piece):
    """The node index of a placeholder's text (``12`` or ``12.6g``)."""
    return int(piece.split(".")[0])


def placeholder_precision(piece):
    """The ``g`` format's precision of a placeholder's text (``12.6g``: 6), or None (its repr)."""
    return int(piece.split(".")[1][:-1]) if "." in piece else None


class Trace:
    """The nodes of one run of a model function on symbols, and the forks it met."""

    def __init__(self, script=()):
        self.script = list(script)
        self.root = []            # the top-level statements (Syms and Loops) in order
        self.blocks = [self.root]
        self.guards = []          # conditions of the lazily traced branches being traced
        self.decisions = []       # (position in stream, truth node, site, value taken, guards)
        self.decision_counts = []  # the node count when each decision was taken
        self.count = 0
        self.nodes = {}           # index -> Sym (for the placeholders of messages)
        self.inputs = {}          # (area, index) -> Sym
        self.ending = None        # ("ok", outputs) or ("fail", message, outputs)
        self.stream = None        # root with each loop's body in its place (:meth:`finish`)
        self.boundary = None      # where the model's read_parameters() returned (:meth:`mark`)
        self.calls = []           # the subroutine calls being traced, outermost first

    def add(self, node):
        self.count += 1
        self.nodes[self.count] = node
        self.blocks[-1].append(node)
        return self.count

    def input(self, area, index, kind="f"):
        key = (area, index)
        if key not in self.inputs:
            self.inputs[key] = Sym(self, "input", key, kind)
        return self.inputs[key]

    def make(self, op, args, kind, raises=False):
        node = Sym(self, op, tuple(args), kind, tuple(self.guards) if raises else None)
        if raises:
            self.route(node)
        return node

    def route(self, node):
        """Where a ``try`` of the model catches an exception ``node`` can raise: a fork on whether it
        raised it (its guard included); on that path the exception is raised here, in Python, and
        the model's own ``except`` runs."""
        codes = [code for code in RAISES.get(node.op, ()) if _catches(EXCEPTION_TYPES[code])]
        if not codes:
            return
        node.caught = tuple(codes)
        for code in codes:
            raised = Sym(self, "raised", (node, code), "b")
            if self.decide(raised, exception=True):
                exc = eval(EXCEPTIONS[code], {"__builtins__": builtins})
                exc.native_routed = True
                raise exc

    def placeholder(self, node, spec=""):
        """``node`` in a message: its repr, or formatted with ``spec`` (``.6g``), at run time."""
        return f"{_PLACEHOLDER}{node.index}{spec}{_PLACEHOLDER}"

    def select(self, cond, a, b):
        if isinstance(a, tuple) or isinstance(b, tuple):
            if not (isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b)):
                unsupported("choose() with branches of different shapes")
            return tuple(self.select(cond, x, y) for x, y in zip(a, b))
        if not (_number(a) and _number(b)):
            unsupported("choose() of values that are not numbers")
        if a is b:
            return a
        return self.make("select", (cond, a, b), "f" if "f" in (_kind(a), _kind(b)) else _kind(a))

    def decide(self, node, exception=False):
        """A fork: the outcome this run takes (the script's, else True).  Inside a ``choose()`` branch
        (in C: where its guards hold) or a ``repeat()`` body, one side of it must end the call with
        an error (a check; checked when the paths are emitted, :mod:`fmu_build.native.emit`)."""
        where = site()
        truth = node.truth()
        k = len(self.decisions)
        value = self.script[k] if k < len(self.script) else True
        block = self.blocks[-1]
        self.decisions.append(((block, len(block)), truth, where, value, tuple(self.guards)))
        self.decision_counts.append(self.count)
        return value

    def leave(self, exc, where, start):
        """``exc`` leaves ``where`` (a choose() branch, a repeat() body) on this path: an error ending
        the call if this path took a decision since ``start`` (the decisions then) -- a check inside it;
        else the code raises there whatever the values: Python raises only where that code runs, a
        select or a loop that runs zero times does not."""
        if isinstance(exc, BuildError) or getattr(exc, "native_routed", False) or len(self.decisions) > start:
            raise exc
        unsupported(f"{exc!r} raised in {where} whatever the values (raise it after an if)")

    def mark(self):
        """Here the model's ``read_parameters()`` returned: what the trace computed before is what the
        parameters give (the native FMU computes it once and keeps it, as the Python FMU keeps its
        attributes).  After :meth:`finish`: ``boundary = (stream position, node count, decisions)``."""
        if len(self.blocks) > 1 or self.guards:
            raise BuildError("internal: read_parameters() returned inside a loop or a choose() branch")
        self.boundary = (len(self.root), self.count, len(self.decisions))

    def parameter_path(self):
        """The outcomes of the decisions taken in ``read_parameters()`` (None if it did not return)."""
        return None if self.boundary is None else tuple(d[3] for d in self.decisions[:self.boundary[2]])

    def finish(self, interned=None):
        """:attr:`stream`: the root statements with each loop's body in its place, between a
        :class:`LoopStart` and a :class:`LoopEnd` (none where the path left from the body); each
        decision's position becomes its place in that stream."""
        stream, places = [], {}
        wanted = {}     # id(block) -> the places in it asked for (decisions, the boundary)
        for (block, i), *_ in self.decisions:
            wanted.setdefault(id(block), set()).add(i)
        if self.boundary is not None:
            wanted.setdefault(id(self.root), set()).add(self.boundary[0])

        def walk(block):
            marks = wanted.get(id(block), ())
            loops = [i for i, statement in enumerate(block) if isinstance(statement, Loop)]
            start, done = len(stream), 0
            for i in loops + [len(block)]:
                stream.extend(block[done:i])
                for k in marks:
                    if done <= k <= i:
                        places[(id(block), k)] = start + k - done
                if i < len(block):
                    loop = block[i]
                    stream.append(LoopStart(loop))
                    walk(loop.block)
                    if loop.results is not None:
                        stream.append(LoopEnd(loop))
                start, done = len(stream), i + 1
        walk(self.root)
        self.stream = stream
        if self.boundary is not None:
            self.boundary = (places[(id(self.root), self.boundary[0])], *self.boundary[1:])
        self.decisions = [(places[(id(block), i)], *rest) for (block, i), *rest in self.decisions]
        interned = {} if interned is None else interned
        self.prefix_ids = [interned.setdefault((), 0)]    # the decisions before, as a number
        for d in self.decisions:
            self.prefix_ids.append(interned.setdefault((self.prefix_ids[-1], d[3]), len(interned)))

    def exception_text(self, exc):
        """The ``repr`` of the model's exception ``exc`` (with the placeholders of the symbols in its
        message), or a BuildError if it is not a ``raise`` of the model's code (a tracing problem)."""
        tb = exc.__traceback__
        while tb is not None and tb.tb_next is not None:
            tb = tb.tb_next
        where = "(unknown)"
        if tb is not None:
            name = os.path.abspath(tb.tb_frame.f_code.co_filename)
            where = f"{source_name(name, tb.tb_frame.f_globals.get('__name__'))}:{tb.tb_lineno}"
            # the model's code: not the tracer's, nor Python's own library
            library = _library()
            inside = not name.startswith(_HERE) and not any(name.startswith(path + os.sep) for path in library)
            if inside and linecache.getline(name, tb.tb_lineno).lstrip().startswith("raise"):
                return re.sub(r"\\x00(\d+(?:\.\d+g)?)\\x00", "\x00\\1\x00", repr(exc))
        raise BuildError(f"{where}: the traced code raised {exc!r}, which is not a raise of the model's (is the code"
                         " outside the subset the native build supports, fmu_build/native/trace.py?)") from exc

    def log(self, level, text):
        """The model logs ``text`` (FMI status ``level``) here: where its guard holds and nothing raised before."""
        nodes = [self.nodes[placeholder_index(piece)] for k, piece in enumerate(text.split(_PLACEHOLDER)) if k % 2]
        self.make("log", (level, text, *nodes), "f", raises=True)

    def key(self, index):
        """Node ``index`` as the same node across the paths that share it: the decisions before it (a
        number, the same for the paths of one :func:`explore` that share them), and it."""
        k = bisect.bisect_left(self.decision_counts, index)
        return (self.prefix_ids[k], index)

    def subroutine(self, function, args, kwargs):
        """A call of a ``fmu_common.traceable.subroutine``: traced in place between a :class:`CallStart`
        and a :class:`CallEnd` (none where it raised), which the C writes as a call of one function
        (:mod:`fmu_build.native.outline`; a call inside one that is written in place may be one)."""
        start = CallStart(getattr(function, "__qualname__", "subroutine"), site(), self.count, len(self.calls))
        depth = len(self.blocks)
        self.blocks[-1].append(start)
        self.calls.append(start)
        try:
            result = function(*args, **kwargs)
        finally:
            self.calls.pop()
        if len(self.blocks) != depth:
            raise BuildError("internal: a subroutine returned inside a loop")
        self.blocks[-1].append(CallEnd(start, self.count))
        return result

    def loop(self, n, body, carry):
        for call in self.calls:
            call.has_loop = True
        phis = tuple(Sym(self, "phi", (), "f" if _kind(x) == "f" else "i") for x in carry)
        block = []
        self.blocks.append(block)
        start = len(self.decisions)
        index = Sym(self, "index", (), "i")
        try:
            results = body(index, *phis)
        except Exception as exc:
            self.blocks.pop()
            self.blocks[-1].append(Loop(n, tuple(carry), phis, index, block, None))   # left from its body
            self.leave(exc, "a repeat() body", start)
        self.blocks.pop()
        results = tuple(results)
        if len(results) != len(carry) or not all(_number(x) for x in results):
            unsupported("a repeat() body that does not return one number per carried value")
        for phi, x in zip(phis, results):
            if phi.kind == "i" and _kind(x) == "f":
                unsupported("a repeat() carry that starts as an integer and becomes a float")
        loop = Loop(n, tuple(carry), phis, index, block, results)
        self.blocks[-1].append(loop)
        return tuple(Sym(self, "loopout", (loop, k), phi.kind) for k, phi in enumerate(phis))


# ---- math and builtins for the traced modules ------------------------------------------------

def _math_1(name, kind="f", check="math"):
    real = getattr(math, name)

    def function(x):
        if not isinstance(x, Sym):
            return real(x)
        return x.trace.make(name, (x,), kind, raises=check is not None)
    function.__name__ = name
    return function


def _copysign(x, y):
    s = x if isinstance(x, Sym) else y if isinstance(y, Sym) else None
    if s is None:
        return math.copysign(x, y)
    return s.trace.make("copysign", (x, y), "f")


def _fabs(x):
    return x.trace.make("fabs", (x,), "f") if isinstance(x, Sym) else math.fabs(x)


class _SymbolicMath(types.ModuleType):
    """``math`` as the traced modules see it: symbols give nodes, numbers what ``math`` gives."""

    def __init__(self):
        super().__init__("math")
        for name in ("pi", "e", "inf", "nan", "tau"):
            setattr(self, name, getattr(math, name))
        for name in ("exp", "tanh", "sqrt", "cos", "sin"):
            setattr(self, name, _math_1(name))
        for name in ("ceil", "floor"):
            setattr(self, name, _math_1(name, "i"))
        for name in ("isfinite", "isnan", "isinf"):
            setattr(self, name, _math_1(name, "b", None))
        self.copysign = _copysign
        self.fabs = _fabs

    def __getattr__(self, name):
        real = getattr(math, name)

        def function(*args, **kwargs):
            if any(isinstance(a, Sym) for a in args):
                unsupported(f"math.{name}")
            return real(*args, **kwargs)
        return function


SYMBOLIC_MATH = _SymbolicMath()
_BUILTINS = {name: getattr(builtins, name) for name in ("min", "max", "all", "any", "sum")}


def _extreme(name, op):
    real = _BUILTINS[name]

    def function(*args, **kwargs):
        items = list(args[0]) if len(args) == 1 else list(args)
        if not any(isinstance(x, Sym) for x in items):
            return real(items, **kwargs)    # the items: a generator argument is consumed
        if kwargs:
            unsupported(f"{name}() with {', '.join(kwargs)}")
        best = items[0]
        for x in items[1:]:     # Python: best = x if x OP best (OP: > for max, < for min)
            s = x if isinstance(x, Sym) else best
            if not isinstance(x, Sym) and not isinstance(best, Sym):
                best = x if (x > best if op == ">" else x < best) else best
                continue
            best = s.trace.select(s.trace.make(op, (x, best), "b"), x, best)
        return best
    function.__name__ = name
    return function


def _logical(name):
    real = _BUILTINS[name]

    def function(iterable):
        iterator = iter(iterable)
        trace, terms = None, []
        while True:
            if trace is not None:   # the next item is computed only if Python would compute it
                trace.guards.append((terms[-1], name == "all"))
            try:
                x = next(iterator)
            except StopIteration:
                x = StopIteration
            finally:
                if trace is not None:
                    trace.guards.pop()
            if x is StopIteration:
                break
            if not isinstance(x, Sym):
                if bool(x) != (name == "all"):
                    return name == "any"   # Python stops here whatever the symbols before were
                continue
            trace = x.trace
            t = x.truth()
            if terms:
                t = trace.make("and" if name == "all" else "or", (terms[-1], t), "b")
            terms.append(t)
        if trace is None:
            return real(())
        return terms[-1]
    function.__name__ = name
    return function


def _sum(iterable, start=0):
    items = list(iterable)
    if sys.version_info >= (3, 12) and any(isinstance(x, Sym) for x in items):
        unsupported("sum() of floats on Python >= 3.12 (compensated there; write a left fold)")
    total = start
    for x in items:
        total = total + x
    return total


TRACED_BUILTINS = {"min": _extreme("min", "<"), "max": _extreme("max", ">"), "all": _logical("all"),
                   "any": _logical("any"), "sum": _sum}
RUNTIME_PACKAGES = ("fmu_common", "fmu_plant", "fmu_controller", "fmu_trajectory")


class patched:
    """While active: the model packages' ``math`` (and the functions they imported from it) is
    :data:`SYMBOLIC_MATH`'s, and min/max/all/any/sum are the traced ones."""

    def __init__(self, packages=RUNTIME_PACKAGES, modules=(), trace=None):
        self.packages, self.modules, self.trace = packages, modules, trace

    def __enter__(self):
        self.saved = []
        for name, module in list(sys.modules.items()):
            if module is None or not (name.split(".")[0] in self.packages or module in self.modules):
                continue
            if self.trace is not None and "subroutine_tracer" in vars(module):   # fmu_common.traceable
                self.saved.append((module, "subroutine_tracer", module.subroutine_tracer))
                module.subroutine_tracer = self.trace.subroutine
            if getattr(module, "math", None) is math:
                self.saved.append((module, "math", math))
                module.math = SYMBOLIC_MATH
            # ``from math import cos, sin`` (the robots' generated dynamics): those names, too
            for attribute, value in list(vars(module).items()):
                if callable(value) and getattr(math, attribute, None) is value:
                    self.saved.append((module, attribute, value))
                    setattr(module, attribute, getattr(SYMBOLIC_MATH, attribute))
        for name, function in TRACED_BUILTINS.items():
            self.saved.append((builtins, name, _BUILTINS[name]))
            setattr(builtins, name, function)
        return self

    def __exit__(self, *exc):
        for module, name, value in reversed(self.saved):
            setattr(module, name, value)
        return False


class Failed(Exception):
    """The traced code called the model's ``fail`` (the path ends with an error)."""


ERROR_PATHS_PER_PATH = 16


def explore(run, limit=64, modules=(), prefixes=None):
    """Every path of ``run(trace)`` through its forks: a list of finished :class:`Trace`\\ s.

    ``run`` sets ``trace.ending``; it is called once per path with the decisions to take in
    ``trace.script`` (True where not given); the paths share their common prefix of nodes.  At most
    ``limit`` paths end normally; those that end with an error (a check of a model's input that
    raises: one per entry of an n x n matrix) count apart, up to ``ERROR_PATHS_PER_PATH * limit``.
    ``prefixes``: only the paths that begin with one of these decisions (read_parameters()'s paths that
    return, for the init and the step: its others end the same way whatever follows).
    """
    paths, pending = [], [list(p) for p in prefixes] if prefixes is not None else [[]]
    fixed = {tuple(p): len(p) for p in pending}
    interned = {}
    collecting = gc.isenabled()
    gc.disable()    # the traces are many small objects without cycles to collect: about a third of the time
    try:
        return _explore(run, limit, modules, paths, pending, fixed, interned)
    finally:
        if collecting:
            gc.enable()


def _explore(run, limit, modules, paths, pending, fixed, interned):
    while pending:
        script = pending.pop(0)
        trace = Trace(script)
        with patched(modules=modules, trace=trace):
            run(trace)
        if trace.ending is None:
            raise BuildError("internal: a traced run ended without an outcome")
        trace.finish(interned)
        for k in range(max(len(script), fixed.get(tuple(script), 0)), len(trace.decisions)):
            pending.append([d[3] for d in trace.decisions[:k]] + [not trace.decisions[k][3]])
        paths.append(trace)
        errors = sum(1 for p in paths if p.ending[0] in ("fail", "raise"))
        if len(paths) - errors > limit or errors > ERROR_PATHS_PER_PATH * limit:
            sites = sorted({d[2] for p in paths for d in p.decisions})
            raise BuildError(f"more than {limit} paths (or {ERROR_PATHS_PER_PATH * limit} ending with an error) through"
                             f" the traced code; its data-dependent branches are at"
                             f" {', '.join(sites)}: make some of them selects (fmu_common.traceable.choose)")
    return paths
