"""C for traced paths: one ``const double`` per node, in the trace's order; a fork is an ``if``.

Every node is one C operation on doubles (the operations of :mod:`fmu_build.native.trace`); the
operations where Python raises go through the helpers of ``native_rt.h``, which compute the same
double and set ``err`` to the exception's code (first one wins) where their guard holds.
"""
import math

from fmu_build.native.trace import (BuildError, CallEnd, CallStart, Loop, LoopEnd, LoopStart, Sym, placeholder_index,
                                    placeholder_precision)

_INFIX = {"+": "+", "-": "-", "*": "*"}
_COMPARE = {"<": "<", "<=": "<=", ">": ">", ">=": ">=", "==": "==", "!=": "!="}


def literal(x):
    """A C literal for the Python number ``x`` as Python would use it in float arithmetic."""
    x = float(x)
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "HUGE_VAL" if x > 0 else "(-HUGE_VAL)"
    text = x.hex()
    return f"({text})" if text.startswith("-") else text


def c_string(text):
    """``text`` as a C string literal (UTF-8, every byte outside printable ASCII as an octal escape)."""
    out = []
    for byte in text.encode("utf-8"):
        ch = chr(byte)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= byte < 127 and ch != "?":   # '?' against trigraphs
            out.append(ch)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def _guard(guards):
    if not guards:
        return "1"
    return " && ".join(f"(v{c.index} {'!=' if polarity else '=='} 0.0)" for c, polarity in guards)


class Used:
    """The nodes a set of paths needs: what their endings, forks and messages read, and every
    node that can raise (its check is a side effect); a node is known by :meth:`Trace.key`."""

    def __init__(self):
        self.nodes = set()

    def need(self, x, trace):
        pending = [x]
        while pending:
            x = pending.pop()
            if isinstance(x, Loop):
                key = (trace.key(x.index.index), "loop")
                if key in self.nodes:
                    continue
                self.nodes.add(key)
                pending.extend([x.n, *x.inits, *(x.results or ()), *x.phis])   # None: left from its body
                pending.extend(self._checked(x.block))
                continue
            if not isinstance(x, Sym) or trace.key(x.index) in self.nodes:
                continue
            self.nodes.add(trace.key(x.index))
            if x.op == "loopout":
                pending.append(x.args[0])
                continue
            if x.op != "input":
                pending.extend(a for a in x.args if isinstance(a, (Sym, Loop)))
            if x.guard:
                pending.extend(c for c, _ in x.guard)

    @staticmethod
    def _checked(statements):
        """What the checks of the raising nodes among ``statements`` read (not the nodes: their values
        may be unused), and their loops."""
        for node in statements:
            if isinstance(node, Loop):
                yield node
            elif isinstance(node, (CallStart, CallEnd)):
                continue
            elif node.guard is not None:
                yield from (a for a in node.args if isinstance(a, Sym))
                yield from (c for c, _ in node.guard)

    def statements(self, statements, trace):
        for x in self._checked(statements):
            self.need(x, trace)


def value(x):
    return f"v{x.index}" if isinstance(x, Sym) else literal(x)


class Emitter:
    """Writes the C of traced statements; ``inputs(area, index)`` gives the C of an input node."""

    def __init__(self, inputs, used, indent="    "):
        self.inputs, self.used, self.lines, self.indent = inputs, used, [], indent

    def line(self, text, depth):
        self.lines.append(self.indent * depth + text)

    def statements(self, statements, depth):
        """The C of a piece of a path's stream, from ``depth``; returns the depth it ends at (inside
        a loop's body when the piece enters it)."""
        for node in statements:
            if isinstance(node, LoopStart):
                loop = node.loop
                for phi, init in zip(loop.phis, loop.inits):
                    self.line(f"double v{phi.index} = {value(init)};", depth)
                i = f"v{loop.index.index}"
                self.line(f"for (double {i} = 0.0; {i} < {value(loop.n)}; {i} += 1.0) {{", depth)
                depth += 1
            elif isinstance(node, LoopEnd):
                loop = node.loop
                for k, result in enumerate(loop.results):
                    self.line(f"const double next{k} = {value(result)};", depth)
                for k, phi in enumerate(loop.phis):
                    self.line(f"v{phi.index} = next{k};", depth)
                depth -= 1
                self.line("}", depth)
            elif not isinstance(node, (CallStart, CallEnd)):   # a call written in place
                self.node(node, depth)
        return depth

    def node(self, x, depth):
        if x.op in ("phi", "index"):
            return
        used = self.trace.key(x.index) in self.used.nodes
        if not used and x.guard is None:
            return
        op = x.op
        if op == "log":   # logged where Python logs it: its guard holds and nothing raised before
            self.line(f"if (err == 0 && {_guard(x.guard)}) {{", depth)
            message(self, x.args[1], depth + 1, self.trace)
            self.line(f"native_log(c, {x.args[0]}, text.text);", depth + 2)
            self.line("}", depth + 1)
            self.line("}", depth)
            return
        if op == "call":   # a primitive: its outputs in an array, read by its callout nodes
            name, n_out, inputs = x.args[0], x.args[1], x.args[2:]
            self.line(f"double v{x.index}[{n_out}];", depth)
            self.line(f"{{ double in[{len(inputs)}] = {{{', '.join(value(a) for a in inputs)}}};"
                      f" rt_{name}({len(inputs)}, in, v{x.index}); }}", depth)
            return
        a = [] if op in ("input", "loopout", "callout") else [value(arg) for arg in x.args]
        if op == "input":
            expr = self.inputs(*x.args)
        elif op in _INFIX:
            expr = f"{a[0]} {_INFIX[op]} {a[1]}"
        elif op in _COMPARE:
            expr = f"({a[0]} {_COMPARE[op]} {a[1]}) ? 1.0 : 0.0"
        elif op in ("and", "or"):
            expr = f"(({a[0]} != 0.0) {'&&' if op == 'and' else '||'} ({a[1]} != 0.0)) ? 1.0 : 0.0"
        elif op == "neg":
            expr = f"-{a[0]}"
        elif op == "fabs":
            expr = f"fabs({a[0]})"
        elif op == "copysign":
            expr = f"copysign({a[0]}, {a[1]})"
        elif op == "select":
            expr = f"({a[0]} != 0.0) ? {a[1]} : {a[2]}"
        elif op in ("isfinite", "isnan", "isinf"):
            expr = f"{op}({a[0]}) ? 1.0 : 0.0"
        elif op == "callout":
            expr = f"v{x.args[0].index}[{x.args[1]}]"
        elif op == "raised":   # whether the node raised the caught exception (its guard held)
            expr = f"(e{x.args[0].index} == {x.args[1]}) ? 1.0 : 0.0"
        elif op == "loopout":
            loop, k = x.args
            expr = f"v{loop.phis[k].index}"
        elif op == "/":
            expr = f"rt_div({a[0]}, {a[1]}, &err, {_guard(x.guard)})"
        elif op == "**":
            expr = f"rt_pow({a[0]}, {a[1]}, &err, {_guard(x.guard)})"
        elif op in ("exp", "tanh", "sqrt", "cos", "sin"):
            expr = f"rt_math1({op}({a[0]}), {a[0]}, {5 if op == 'exp' else 4}, &err, {_guard(x.guard)})"
        elif op in ("ceil", "floor"):
            expr = f"rt_{op}({a[0]}, &err, {_guard(x.guard)})"
        else:
            raise AssertionError(f"no C for the node {op}")
        if x.caught:   # its own code: the caught ones go to the model's except (a fork), the others to err
            expr = expr.replace("&err,", f"&e{x.index},")
            self.line(f"int e{x.index} = 0;", depth)
            self.line(f"const double v{x.index} = {expr};" if used else f"(void)({expr});", depth)
            uncaught = "".join(f" && e{x.index} != {code}" for code in x.caught)
            self.line(f"if (e{x.index} != 0{uncaught} && err == 0) err = e{x.index};", depth)
            return
        if used:
            self.line(f"const double v{x.index} = {expr};", depth)
        else:
            self.line(f"(void)({expr});", depth)


def message(emitter, text, depth, trace):
    """C that builds the Python message ``text`` (with the trace's placeholders) in ``text``: one call of
    rt_text_format, its template the text with a marker where each value goes."""
    emitter.line("{", depth)
    emitter.line("RtText text;", depth + 1)   # not t: that is the step's time
    template, values = [], []
    for k, piece in enumerate(text.split("\x00")):
        if k % 2 == 0:
            template.append(piece.replace("\x01", "\x01\x01"))
            continue
        node, precision = trace.nodes[placeholder_index(piece)], placeholder_precision(piece)
        if precision is not None and not 0 <= precision <= 9:
            raise BuildError(f"the format .{precision}g in a message: only precisions 0 to 9")
        template.append("\x01g" + str(precision) if precision is not None else "\x01" + {"f": "r", "i": "i", "b": "b"}[node.kind])
        values.append(f"v{node.index}")
    arguments = "".join(", " + v for v in values)
    emitter.line(f"rt_text_format(&text, {c_string(''.join(template))}{arguments});", depth + 1)
    return "text.text"


def message_nodes(text, trace):
    return [trace.nodes[placeholder_index(piece)] for k, piece in enumerate(text.split("\x00")) if k % 2]


def _signature(node):
    if isinstance(node, (LoopStart, LoopEnd)):
        return (type(node).__name__, node.loop.index.index)
    if isinstance(node, (CallStart, CallEnd)):
        return (type(node).__name__, node.count)
    return (node.index, node.op, node.kind, tuple(a.index if isinstance(a, Sym) else repr(a) for a in node.args
                                                if not isinstance(a, Loop)), node.guard is not None)


def _condition(decision, value):
    """C that is true where a path with ``value`` at ``decision`` goes: its guards (the choose()
    branches it is inside) hold and its truth node is ``value``."""
    _, truth, _, _, guards = decision
    terms = [f"v{c.index} {'!=' if polarity else '=='} 0.0" for c, polarity in guards]
    terms.append(f"v{truth.index} {'!=' if value else '=='} 0.0")
    return " && ".join(f"({t})" for t in terms) if len(terms) > 1 else terms[0]


def _open_loop(trace, end):
    """The index node of the innermost loop whose body ``trace.stream[:end]`` is in, or None."""
    if not hasattr(trace, "_loop_marks"):    # [(stream position, innermost open loop from there)]
        marks, open_loops = [(0, None)], []
        for position, statement in enumerate(trace.stream):
            if isinstance(statement, LoopStart):
                open_loops.append(statement.loop.index.index)
            elif isinstance(statement, LoopEnd):
                open_loops.pop()
            else:
                continue
            marks.append((position + 1, open_loops[-1] if open_loops else None))
        trace._loop_marks = marks
    found = None
    for position, loop in trace._loop_marks:
        if position > end:
            break
        found = loop
    return found


def _runs_to_end_of(path, loop, start):
    """Whether ``path`` goes on to the end of the body of the loop with index node ``loop``."""
    if not hasattr(path, "_loop_ends"):
        path._loop_ends = {}
        for position, statement in enumerate(path.stream):
            if isinstance(statement, LoopEnd):
                path._loop_ends.setdefault(statement.loop.index.index, []).append(position)
    return any(position >= start for position in path._loop_ends.get(loop, ()))


def reads(trace, position, decided, roots):
    """{index: node} of the nodes that ``trace`` reads from stream position ``position`` and decision
    ``decided`` on (its statements, loops, forks and ending)."""
    found = {}

    def read(x):
        if isinstance(x, Sym):
            found[x.index] = x
    for statement in trace.stream[position:]:
        if isinstance(statement, LoopStart):
            read(statement.loop.n)
            for x in statement.loop.inits:
                read(x)
        elif isinstance(statement, LoopEnd):
            for x in statement.loop.results:
                read(x)
        elif isinstance(statement, (CallStart, CallEnd)):
            continue
        else:
            if statement.op not in ("input", "loopout"):
                for a in statement.args:
                    read(a)
            for c, _ in statement.guard or ():
                read(c)
    for _, truth, _, _, guards in trace.decisions[decided:]:
        read(truth)
        for c, _ in guards:
            read(c)
    for x in roots(trace):
        read(x)
    return found


def parameter_nodes(trace, roots):
    """The nodes computed before ``trace.boundary`` (by read_parameters) that the rest of the path reads:
    what the native FMU keeps between calls (the Python FMU's attributes)."""
    position, count, decided = trace.boundary
    return {i: x for i, x in reads(trace, position, decided, roots).items() if i <= count}


def emit_paths(paths, inputs, ending, roots, depth=1, start=(0, 0), outliner=None):
    """C statements for the traced ``paths`` of one function (:func:`fmu_build.native.trace.explore`):
    the shared prefix once, each fork an ``if`` whose side with fewer paths is inside it and the
    other follows (every path ends with a return); ``ending(emitter, trace, depth)`` writes a path's
    end, ``roots(trace)`` lists the values that end reads; ``start``: (decision, stream position) the
    paths are emitted from (the same for all; what comes before is the caller's).  A fork inside a loop's body is a check:
    the side that leaves the call goes inside the ``if``, the one that runs the body on after it.
    ``outliner``: a :class:`fmu_build.native.outline.Outliner`, which writes the subroutines' calls as
    calls of their functions (None: in place)."""
    from fmu_build.native.outline import first_decision_after

    if outliner is not None:
        outliner.plan(paths, start[1], _open_loop, _runs_to_end_of, roots)
    used = Used()
    for trace in paths:
        used.statements(trace.root, trace)
        for _, truth, _, _, guards in trace.decisions:
            used.need(truth, trace)
            for c, _ in guards:
                used.need(c, trace)
        for x in roots(trace):
            used.need(x, trace)
    if outliner is not None:    # what each called function reads is computed before the call
        for site in outliner.sites.values():
            for x in site.slots if site is not None else ():
                used.need(x, site.trace)
    emitter = Emitter(inputs, used)

    def call(group, k, site, depth):
        """The outlined call ``site`` of ``group`` at decision ``k``: the call, each check's leaving paths,
        then the paths that go on."""
        s, e, form = site.s, site.e, site.form
        name = s    # the call's position: one name per call in a C scope
        emitter.trace = site.trace
        for x in site.trace.stream[s + 1:e]:    # the inputs first read in the call
            if isinstance(x, Sym) and x.op == "input":
                emitter.node(x, depth)
        if site.slots:
            emitter.line(f"const double a{name}[{len(site.slots)}] = {{{', '.join(value(x) for x in site.slots)}}};", depth)
        emitter.line(f"double o{name}[{form.name.upper()}_OUTPUTS];", depth)
        emitter.line(f"const int r{name} = {form.name}(c, &err, {f'a{name}' if site.slots else 'NULL'}, o{name});", depth)
        if not site.exits:
            emitter.line(f"(void)r{name};", depth)
        members, blocks, lines = {id(p) for p in group}, {}, emitter.lines
        for number, (j, _) in enumerate(site.exits, start=1):
            leaving = [p for p in site.leaving[j] if id(p) in members]
            if not leaving:     # the plan outlines a call only where each check has paths leaving it
                raise RuntimeError("internal: a check of a subroutine with no path leaving there")
            emitter.lines = []
            for index, slot in site.kept[j]:
                emitter.line(f"const double v{index} = o{name}[{slot}];", depth + 1)
                emitter.line(f"(void)v{index};", depth + 1)
            tree(leaving, j + 1, leaving[0].decisions[j][0], depth + 1)
            blocks.setdefault(tuple(emitter.lines), []).append((number, leaving[0].decisions[j][2]))
        emitter.lines = lines
        for block, checks in blocks.items():   # the checks whose leaving paths are written alike, once
            sites = ", ".join(dict.fromkeys(where for _, where in checks))
            emitter.line(f"if ({' || '.join(f'r{name} == {number}' for number, _ in checks)}) {{  /* {sites} */", depth)
            emitter.lines.extend(block)
            emitter.line("}", depth)
        going_on = [p for p in site.going_on if id(p) in members]
        emitter.trace = going_on[0]
        for index, slot in site.kept[None]:
            emitter.line(f"const double v{index} = o{name}[{slot}];", depth)
            emitter.line(f"(void)v{index};", depth)
        tree(going_on, first_decision_after(going_on[0], e), e, depth)

    def tree(group, k, start, depth):
        first = group[0]
        emitter.trace = first
        end = first.decisions[k][0] if k < len(first.decisions) else len(first.stream)
        segment = first.stream[start:end]
        if len(group) > 1:    # one other run (all of them: quadratic in the paths)
            other = group[-1]
            if [_signature(n) for n in other.stream[start:end]] != [_signature(n) for n in segment]:
                raise RuntimeError("the traced code did not do the same operations on two runs with the same"
                                   " decisions (is it deterministic?)")
        for statement in segment:
            if isinstance(statement, LoopStart) and \
                    not any(_runs_to_end_of(p, statement.loop.index.index, start) for p in group):
                raise BuildError(f"a repeat() body that raises whatever the values (at {first.decisions[k][2]})")
        found = outliner.next_site(first, start, end) if outliner is not None else None
        if found is not None:
            depth = emitter.statements(first.stream[start:found[0]], depth)
            call(group, k, found[1], depth)
            return
        depth = emitter.statements(segment, depth)
        if k == len(first.decisions):
            if len(group) != 1:
                raise RuntimeError("internal: paths with the same decisions")
            ending(emitter, first, depth)
            return
        decision = first.decisions[k]
        taken = [p for p in group if p.decisions[k][3]]
        other = [p for p in group if not p.decisions[k][3]]
        inside, after, value = (taken, other, True) if len(taken) <= len(other) else (other, taken, False)
        loop = _open_loop(first, end)
        if loop is not None:    # in a loop's body: the side that runs the body on follows the if
            goes_on = [any(_runs_to_end_of(p, loop, end) for p in side) for side in (inside, after)]
            if all(goes_on):
                raise BuildError(f"{decision[2]}: a data-dependent branch inside a repeat() body (only a check"
                                 " whose one side ends the call with an error is supported there)")
            if goes_on[0]:
                inside, after, value = after, inside, not value
        emitter.line(f"if ({_condition(decision, value)}) {{  /* {decision[2]} */", depth)
        tree(inside, k + 1, end, depth + 1)
        emitter.line("}", depth)
        tree(after, k + 1, end, depth)

    tree(paths, start[0], start[1], depth)
    return emitter.lines
