"""Subroutines: each call of a ``fmu_common.traceable.subroutine`` becomes a call of one C function,
shared by every call whose operations are the same (the same operations on other values), instead of
its operations written out where it is called.

A call is a piece of a path's stream between a :class:`~fmu_build.native.trace.CallStart` and its
:class:`~fmu_build.native.trace.CallEnd`.  Its function has the nodes of that piece; what they read
from before the call comes in ``in[]``, what is read after it goes out in ``out[]``.  A fork inside
the call must be a check: the paths that go on through the call all take one side, the others leave
it there (an exception of the model's); the function returns the check's number there and the caller
writes the leaving paths as before.  A call that is not of this kind (a fork both of whose sides go on
through it, a repeat() inside it) is written in place.  The operations and their order are the same
either way: only where the C's code sits changes, not what it computes.
"""
import re

from fmu_build.native.trace import CallEnd, CallStart, LoopStart, Sym


class _Form:
    """One C function: the operations of one call (its first, ``ref`` from stream position ``s`` to
    ``e``) that every call with the same :func:`_key` shares."""

    def __init__(self, name, ref, s, e, exits):
        self.name, self.ref, self.s, self.e, self.exits = name, ref, s, e, exits
        self.outputs = {}   # node index in ref -> slot of out[]
        self.inner = {}     # stream position in ref -> _Inner: the calls inside that are calls of a function

    def output(self, offset):
        """The slot of out[] of the node ``offset`` nodes into the call."""
        index = self.ref.stream[self.s].count + offset
        if index not in self.outputs:
            self.outputs[index] = len(self.outputs)
        return self.outputs[index]


class _Site:
    """An outlined call of the paths that share the decisions before it: ``trace`` (one that goes on
    through it) from ``s`` to ``e``, the values it reads from before (``slots``), its checks (``exits``:
    [(decision index, the value that leaves)], as its function's), the paths that leave it
    at each check (``leaving``, by decision index) and those that go on (``going_on``); ``kept``: per check
    (None: after the call) the nodes read after it, [(node index, slot of out[])]."""

    def __init__(self, form, trace, s, e, slots, exits, leaving, kept, going_on):
        self.form, self.trace, self.s, self.e, self.slots, self.exits = form, trace, s, e, slots, exits
        self.leaving, self.kept, self.going_on = leaving, kept, going_on


def _ends(trace):
    """{stream position of a CallStart: that of its CallEnd} (None where the call raised); and in
    ``trace._call_parents`` the position of the call it is inside (None: none)."""
    if not hasattr(trace, "_call_ends"):
        starts, ends, parents, last = {}, {}, {}, {}    # last: level -> position of the latest call of it
        for position, statement in enumerate(trace.stream):
            if isinstance(statement, CallStart):
                starts[id(statement)] = position
                ends[position] = None
                parents[position] = last.get(statement.level - 1)
                last[statement.level] = position
            elif isinstance(statement, CallEnd):
                ends[starts[id(statement.start)]] = position
        trace._call_ends, trace._call_parents = ends, parents
    return trace._call_ends


def _site_id(trace, s):
    """The call at stream position ``s`` as the same call across the paths that share it."""
    return trace.prefix_ids[first_decision_after(trace, s)], s


def _mapper(base, end):
    """(map, slots): ``map(x)`` names a value read in the call by what it is there (a node of the call
    by its offset, a value from before by its slot in ``slots``, a constant by its repr)."""
    slots, order = [], {}

    def local(x):
        return isinstance(x, Sym) and base < x.index <= end and x.op != "input"

    def map_value(x):
        if isinstance(x, Sym):
            if local(x):
                return ("l", x.index - base)
            if x.index not in order:
                order[x.index] = len(slots)
                slots.append(x)
            return ("i", order[x.index])
        if isinstance(x, (bool, int, float, str)):
            return ("c", type(x).__name__, x.hex() if isinstance(x, float) else repr(x))
        raise _NotOutlined
    return map_value, slots, local


class _NotOutlined(Exception):
    """The call is written in place."""


def _key(ref, s, e, exits):
    """The operations of ``ref``'s call from ``s`` to ``e`` and its checks ``exits``, as what they are
    (:func:`_mapper`), and the values they read from before it."""
    start, end = ref.stream[s], ref.stream[e]
    map_value, slots, local = _mapper(start.count, end.count)
    statements = []
    for statement in ref.stream[s + 1:e]:
        if isinstance(statement, (CallStart, CallEnd)):
            continue
        if not isinstance(statement, Sym) or statement.op in ("loopout", "phi", "index"):
            raise _NotOutlined
        if statement.op == "input":
            map_value(statement)    # an input first read here: read before the call
            continue
        args = statement.args
        if statement.op == "log":   # its text names its values by their node numbers: by what they are
            text = re.sub("\x00([0-9]+)", lambda m: "\x00" + repr(map_value(ref.nodes[int(m.group(1))])), args[1])
            args = (args[0], text, *args[2:])
        guard = None if statement.guard is None else tuple((map_value(c), p) for c, p in statement.guard)
        statements.append((statement.op, statement.kind, tuple(map_value(a) for a in args), guard, statement.caught))
    checks = []
    for k, leaving in exits:
        position, truth, _, _, guards = ref.decisions[k]
        checks.append((position - s, map_value(truth), tuple((map_value(c), p) for c, p in guards), leaving))
    return (tuple(statements), tuple(checks)), slots, local


class Outliner:
    """The subroutines of one ``model.c``: planned per :func:`fmu_build.native.emit.emit_paths` call
    (:meth:`plan`), written at the end (:meth:`functions`)."""

    def __init__(self):
        self.forms = {}
        self.sites = {}

    def plan(self, paths, start, open_loop, runs_to_end_of, roots):
        """Decide which calls of ``paths`` (from stream position ``start`` on) become calls of a function."""
        from fmu_build.native.emit import reads

        self.sites, groups, parents = {}, {}, {}     # the decisions' numbering is one explore()'s
        for trace in paths:
            for s, e in _ends(trace).items():
                if s >= start:
                    site_id = _site_id(trace, s)
                    groups.setdefault(site_id, []).append((trace, s, e))
                    parent = trace._call_parents[s]
                    parents[site_id] = (trace.stream[s].level, None if parent is None else _site_id(trace, parent))
        for site_id in sorted(groups, key=lambda i: parents[i][0]):    # outer calls first
            parent = parents[site_id][1]
            if parent is not None and (parent not in self.sites or self.sites[parent] is not None):
                self.sites[site_id] = None    # inside a call that is a function, or before start
                continue
            try:
                self.sites[site_id] = self._site(groups[site_id], open_loop, runs_to_end_of, roots, reads)
            except _NotOutlined:
                self.sites[site_id] = None

    def _site(self, group, open_loop, runs_to_end_of, roots, reads):
        going_on = [(trace, s, e) for trace, s, e in group if e is not None]
        if not going_on or _has_loop(*going_on[0]):
            raise _NotOutlined
        ref, s, e = going_on[0]
        inside = [k for k, d in enumerate(ref.decisions) if s < d[0] <= e]
        outcomes = [ref.decisions[k][3] for k in inside]
        for trace, _, end in going_on:
            if end != e or [trace.decisions[k][3] for k in inside] != outcomes:
                raise _NotOutlined    # a fork inside whose both sides go on: written in place
        leaving = {k: [] for k in inside}
        for trace, _, end in group:
            if end is None:
                k = next((k for k in inside if k < len(trace.decisions) and trace.decisions[k][3] != outcomes[inside.index(k)]),
                         None)
                if k is None:
                    raise _NotOutlined
                leaving[k].append(trace)
        loop = open_loop(ref, s)
        for k, traces in leaving.items():
            if not traces:
                raise _NotOutlined   # a check whose other side was not explored
            if loop is not None and any(runs_to_end_of(t, loop, t.decisions[k][0]) for t in traces):
                raise _NotOutlined
        exits = [(k, not ref.decisions[k][3]) for k in inside]
        key, slots, local = _key(ref, s, e, exits)
        if any(x.op == "call" for x in slots):
            raise _NotOutlined        # a primitive's outputs (an array) read inside
        wanted = {None: {}}
        for trace, _, _ in going_on:
            wanted[None].update({i: x for i, x in reads(trace, e, first_decision_after(trace, e), roots).items() if local(x)})
        for k, traces in leaving.items():
            wanted[k] = {}
            for trace in traces:
                count = trace.decision_counts[k]
                wanted[k].update({i: x for i, x in reads(trace, trace.decisions[k][0], k + 1, roots).items()
                                  if local(x) and i <= count})
        if any(x.op == "call" for nodes in wanted.values() for x in nodes.values()):
            raise _NotOutlined        # a primitive's outputs read after it
        form = self.forms.get(key)
        if form is None:
            form = self.forms[key] = _Form(f"subroutine_{len(self.forms)}", ref, s, e, exits)
        base = ref.stream[s].count
        kept = {k: [(i, form.output(i - base)) for i in sorted(nodes)] for k, nodes in wanted.items()}
        return _Site(form, ref, s, e, slots, exits, leaving, kept, [trace for trace, _, _ in going_on])

    def site(self, trace, s):
        """The outlined call at stream position ``s`` of ``trace``, or None."""
        return self.sites.get(_site_id(trace, s))

    def next_site(self, trace, start, end):
        """(position, site) of the first outlined call of ``trace`` from ``start`` to before ``end``, or None."""
        for s in sorted(_ends(trace)):
            if start <= s < end and self.site(trace, s) is not None:
                return s, self.site(trace, s)
        return None

    def functions(self, emitter_class, used_class):
        """The C of every subroutine, each after those it calls (and before the functions that call it)."""
        while True:     # the calls inside each function: what they give it can grow its callees' outputs
            sizes = [(len(self.forms), [len(f.outputs) for f in self.forms.values()])]
            for form in list(self.forms.values()):
                form.inner = self._inner_calls(form)
            if sizes[0] == (len(self.forms), [len(f.outputs) for f in self.forms.values()]):
                break
        texts, order = {}, []

        def visit(form):     # the callees first
            if form.name in texts:
                return
            texts[form.name] = None
            for inner in form.inner.values():
                visit(inner.form)
            order.append(form)
        for form in list(self.forms.values()):
            visit(form)
        return [_function(form, emitter_class, used_class) for form in order]

    def _inner_calls(self, form):
        """{stream position: _Inner} of the calls directly inside ``form``'s call that are calls of a
        function too (their checks are ``form``'s), registering what ``form`` reads of them."""
        ref, s, e = form.ref, form.s, form.e
        level, ends, found = ref.stream[s].level, _ends(ref), {}
        numbers = {k: number for number, (k, _) in enumerate(form.exits, start=1)}
        for s2 in range(s + 1, e):
            start = ref.stream[s2]
            if not isinstance(start, CallStart) or start.level != level + 1:
                continue
            e2 = ends[s2]
            if e2 is None or _has_loop(ref, s2, e2):
                continue
            exits = [(k, leaving) for k, leaving in form.exits if s2 < ref.decisions[k][0] <= e2]
            try:
                key, slots, local = _key(ref, s2, e2, exits)
            except _NotOutlined:
                continue
            wanted = {}
            for x in ref.stream[e2 + 1:e]:
                if isinstance(x, Sym):
                    for a in (*x.args, *(c for c, _ in x.guard or ())):
                        if local(a):
                            wanted[a.index] = a
            for k, _ in form.exits:
                position, truth, _, _, guards = ref.decisions[k]
                if position > e2:
                    for a in (truth, *(c for c, _ in guards)):
                        if local(a):
                            wanted[a.index] = a
            for index in form.outputs:
                if local(ref.nodes[index]):
                    wanted[index] = ref.nodes[index]
            if any(x.op == "call" for x in (*slots, *wanted.values())):
                continue
            inner = self.forms.get(key)
            if inner is None:
                inner = self.forms[key] = _Form(f"subroutine_{len(self.forms)}", ref, s2, e2, exits)
            base = start.count
            for index in sorted(wanted):
                inner.output(index - base)
            found[s2] = _Inner(inner, s2, e2, slots, [numbers[k] for k, _ in exits],
                               {index: inner.output(index - base) for index in sorted(wanted)})
        return found


class _Inner:
    """A call inside a function's call that is a call of ``form``: its checks are the outer function's
    ``numbers``; ``kept``: {node index: slot of its out[]} of what the outer function reads of it."""

    def __init__(self, form, s, e, slots, numbers, kept):
        self.form, self.s, self.e, self.slots, self.numbers, self.kept = form, s, e, slots, numbers, kept


def _has_loop(trace, s, e):
    return trace.stream[s].has_loop or any(isinstance(x, LoopStart) for x in trace.stream[s + 1:e])


def first_decision_after(trace, e):
    """The index of the first decision after stream position ``e``."""
    k = 0
    while k < len(trace.decisions) and trace.decisions[k][0] <= e:
        k += 1
    return k


def _function(form, emitter_class, used_class):
    """The C function of ``form``, from its first call's nodes."""
    from fmu_build.native.emit import _condition, value

    ref, s, e = form.ref, form.s, form.e
    base, end = ref.stream[s].count, ref.stream[e].count
    inner_ranges = [(ref.stream[i.s].count, ref.stream[i.e].count) for i in form.inner.values()]

    def local(x):
        return isinstance(x, Sym) and base < x.index <= end and x.op != "input"

    def inside_inner(x):
        return any(low < x.index <= high for low, high in inner_ranges)
    nodes = [x for x in ref.stream[s + 1:e] if isinstance(x, Sym) and x.op != "input" and not inside_inner(x)]
    pending = [ref.nodes[i] for i in form.outputs]
    for k, _ in form.exits:
        _, truth, _, _, guards = ref.decisions[k]
        pending += [truth] + [c for c, _ in guards]
    for x in nodes:
        if x.guard is not None:    # can raise: computed whether used or not
            pending += [a for a in x.args if isinstance(a, Sym)] + [c for c, _ in x.guard]
    for call in form.inner.values():
        pending += call.slots
    live, read = set(), set()
    while pending:
        x = pending.pop()
        if not isinstance(x, Sym) or x.index in read:
            continue
        read.add(x.index)
        if local(x) and not inside_inner(x):
            live.add(x.index)
            pending += [a for a in x.args if isinstance(a, Sym)] + [c for c, _ in x.guard or ()]
    used = used_class()
    used.nodes = {ref.key(i) for i in live}
    emitter = emitter_class(None, used)
    emitter.trace = ref
    start = ref.stream[s]
    emitter.line(f"/* {start.name} ({start.site}) */", 0)
    emitter.line(f"#define {form.name.upper()}_OUTPUTS {max(1, len(form.outputs))}", 0)
    emitter.line(f"static int {form.name}(NativeInstance *c, int *error, const double *in, double *out) {{", 0)
    emitter.line("int err = *error;", 1)
    emitter.line("(void)c;", 1)
    emitter.line("(void)in;", 1)
    emitter.line("(void)out;", 1)
    _, slots, _ = _key(ref, s, e, form.exits)     # in the order of every call's
    for slot, x in enumerate(slots):
        if x.index in read:
            emitter.line(f"const double v{x.index} = in[{slot}];", 1)
    exits = {ref.decisions[k][0]: [] for k, _ in form.exits}
    for number, (k, leaving) in enumerate(form.exits, start=1):
        exits[ref.decisions[k][0]].append((number, k, leaving))

    def outputs(count, depth, source=lambda index: f"v{index}"):
        for index, slot in form.outputs.items():
            if index <= count:
                emitter.line(f"out[{slot}] = {source(index)};", depth)
        emitter.line("*error = err;", depth)

    def call(inner):
        """A call of a function inside: its checks return this function's."""
        b, name = inner.s, inner.form.name     # its position: one name per call
        if inner.slots:
            emitter.line(f"const double a{b}[{len(inner.slots)}] = {{{', '.join(value(x) for x in inner.slots)}}};", 1)
        emitter.line(f"double o{b}[{name.upper()}_OUTPUTS];", 1)
        emitter.line(f"const int r{b} = {name}(c, &err, {f'a{b}' if inner.slots else 'NULL'}, o{b});", 1)
        if not inner.numbers:
            emitter.line(f"(void)r{b};", 1)
        low, high = ref.stream[inner.s].count, ref.stream[inner.e].count
        for j, number in enumerate(inner.numbers, start=1):
            k = form.exits[number - 1][0]
            emitter.line(f"if (r{b} == {j}) {{", 1)
            outputs(ref.decision_counts[k], 2,
                    lambda index: f"o{b}[{inner.kept[index]}]" if low < index <= high else f"v{index}")
            emitter.line(f"return {number};", 2)
            emitter.line("}", 1)
        for index, slot in inner.kept.items():
            emitter.line(f"const double v{index} = o{b}[{slot}];", 1)
            emitter.line(f"(void)v{index};", 1)
    position = s + 1
    while position <= e:
        for number, k, leaving in exits.get(position, ()):
            emitter.line(f"if ({_condition(ref.decisions[k], leaving)}) {{", 1)
            outputs(ref.decision_counts[k], 2)
            emitter.line(f"return {number};", 2)
            emitter.line("}", 1)
        if position in form.inner:
            call(form.inner[position])
            position = form.inner[position].e + 1
            continue
        if position < e:
            x = ref.stream[position]
            if isinstance(x, Sym) and x.op != "input":
                emitter.node(x, 1)
        position += 1
    outputs(end, 1, lambda index: value(ref.nodes[index]))
    emitter.line("return 0;", 1)
    emitter.line("}", 0)
    return "\n".join(emitter.lines) + "\n"
