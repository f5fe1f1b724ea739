"""Mutation testing of the project's core: a small AST mutator and a fork-server runner.

Why not mutmut or cosmic-ray: the FMU adapters and the FMI plumbing run inside FMUs,
which ``fmu_build`` (through ``ansftsmc.build``) builds by copying the run-time sources from the checkout that
``ansftsmc`` is imported from.  A mutant therefore has to be a real edit of that copy
(mutmut 3's trampolines select mutants by an environment variable and map tests to
mutants by recording calls, which it cannot see inside an FMU's private copy of the
package; it also leaves module- and class-level constants alone), and each source file
needs its own test subset (cosmic-ray's and mutmut 2's one test command per session and
their many operators per site would cost hours on two cores).  This script does what
they do, with the usual operators, on a scratch copy of the tree:

* operators (one mutant per site and alternative):
  ``binop`` (+ <-> -, * <-> /, // -> /, % -> /, ** -> *), ``augassign`` (the same on +=, ...),
  ``compare`` (< <-> <=, > <-> >=, == <-> !=, is <-> is not, in <-> not in),
  ``boolop`` (and <-> or), ``unary`` (drop -, not, ~; + -> -),
  ``number`` (an int n -> n + 1 and n - 1, a float x -> x + 1), ``bool`` (True <-> False),
  ``string`` (a name-like string s -> s + "XX" where it is data: in a comparison, a tuple, a
  dict, an assignment; not a string passed straight to a call, such as a variable's name in a
  declaration or a look-up, which fails loudly at once; prose, i.e. with a space, is not
  mutated, nor are docstrings and f-strings: messages and descriptions),
  ``return`` (return x -> return None), ``delete`` (a call statement, a raise, an augmented
  assignment, an assignment to an attribute or item, or a re-assignment -> pass),
  ``swap`` (two adjacent positional arguments of a call swapped, neither a literal), ``break``/``continue`` swapped;
* C files (``.c``, ``.h``: the native FMUs' runtime and plumbing, ``fmu_build/native/c``) get C mutants
  by text, one line each (:func:`c_mutants_of`); each is compiled first as the native build does:
  ``stillborn`` if the compiler refuses it, ``identical`` if its object code is the original's (neither
  is scored), and ``invalid`` if the tests pass without any library compiled from it;
* each mutant is written into a scratch copy of the tree, checked to parse, and tested by
  the tests its file's group names (``tools/mutation.toml``) with ``pytest -x`` in a process
  forked from a server that has imported the third-party libraries once (never the
  project's modules, which each child imports afresh from the mutated copy);
* FMUs: the clean FMUs are built once; a child copies them into its ``fmu_dir`` and the
  project's own up-to-date check (source digest -> guid) rebuilds exactly the FMUs whose
  run-time closure contains the mutated file; the child then checks that each such FMU
  holds the mutated text (else the mutant is marked ``invalid``, never ``killed``).  The C
  shim, which is not under test, is compiled once.

Usage (from the repository root, with the project's virtual environment)::

    python tools/mutation.py list [GROUP ...]
    python tools/mutation.py run GROUP [--file PATH] [--jobs N] [--limit N]
    python tools/mutation.py report [GROUP ...]

Results go to ``build/mutation/<group>.jsonl``; ``tools/mutation_equivalent.toml`` lists the
mutants argued equivalent (the report counts them apart), see ``docs/mutation_testing.md``.
"""
import argparse
import ast
import copy
import fnmatch
import hashlib
import importlib
import json
import os
import re
import shutil
import signal
import sys
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CONFIG = Path(__file__).resolve().parent / "mutation.toml"
EQUIVALENT = Path(__file__).resolve().parent / "mutation_equivalent.toml"
RESULTS = REPO / "build" / "mutation"

# ---------------------------------------------------------------------------------------------
# mutants
# ---------------------------------------------------------------------------------------------

BINOP = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult, ast.FloorDiv: ast.Div,
         ast.Mod: ast.Div, ast.Pow: ast.Mult, ast.LShift: ast.RShift, ast.RShift: ast.LShift,
         ast.BitAnd: ast.BitOr, ast.BitOr: ast.BitAnd, ast.BitXor: ast.BitAnd, ast.MatMult: ast.Mult}
COMPARE = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq,
           ast.NotEq: ast.Eq, ast.Is: ast.IsNot, ast.IsNot: ast.Is, ast.In: ast.NotIn, ast.NotIn: ast.In}
NAME_LIKE = re.compile(r"^[A-Za-z_][\w.\[\]{}]{0,40}$")


class Mutant:
    """One mutation: the source span ``[start, stop)`` (byte offsets) replaced by ``text``."""

    def __init__(self, path, function, operator, line, start, stop, original, text):
        self.path, self.function, self.operator, self.line = path, function, operator, line
        self.start, self.stop, self.original, self.text = start, stop, original, text
        self.key = None   # set by mutants_of: stable across unrelated edits of the file

    def apply(self, source_bytes):
        return (source_bytes[:self.start] + self.text.encode() + source_bytes[self.stop:]).decode()

    def describe(self):
        original = " ".join(self.original.split())
        text = " ".join(self.text.split())
        return f"{self.path}:{self.line} [{self.operator}] {original[:120]}  ->  {text[:120]}"


def _docstring_nodes(tree):
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                found.add(id(body[0]))
                found.add(id(body[0].value))
    return found


class _Collector(ast.NodeVisitor):
    """Walk a module and record (node, operator, replacement node or text) for every site."""

    def __init__(self, source, functions):
        self.source = source
        self.functions = functions        # fnmatch patterns of qualified names, or None: all
        self.scope = []
        self.sites = []
        self.skip = set()
        self.assigned = [set()]           # names bound so far in each function scope

    # ---- scoping ---------------------------------------------------------------------------
    def qualname(self):
        return ".".join(self.scope) or "<module>"

    def active(self):
        if self.functions is None:
            return True
        name = self.qualname()
        return any(fnmatch.fnmatchcase(name, pattern) for pattern in self.functions)

    def add(self, node, operator, replacement):
        if self.active():
            self.sites.append((node, operator, replacement, self.qualname()))

    def visit_ClassDef(self, node):
        for decorator in node.decorator_list:
            self.visit(decorator)
        self.scope.append(node.name)
        for statement in node.body:
            self.visit(statement)
        self.scope.pop()

    def visit_FunctionDef(self, node):
        for decorator in node.decorator_list:
            self.visit(decorator)
        self.scope.append(node.name)
        for default in node.args.defaults + [d for d in node.args.kw_defaults if d is not None]:
            self.visit(default)
        names = {a.arg for a in node.args.args + node.args.kwonlyargs + node.args.posonlyargs}
        self.assigned.append(names)
        for statement in node.body:
            self.visit(statement)
        self.assigned.pop()
        self.scope.pop()

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_If(self, node):
        test = node.test
        if isinstance(test, ast.Compare) and isinstance(test.left, ast.Name) and test.left.id == "__name__":
            return   # script entry point
        self.generic_visit(node)

    # ---- skipped subtrees --------------------------------------------------------------------
    def visit_JoinedStr(self, node):
        return   # f-strings: messages

    def visit_AnnAssign(self, node):
        if node.value is not None:
            self.visit(node.value)

    def visit_arg(self, node):
        return   # annotations

    def visit_Assign(self, node):
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            return
        self._statement_removal(node)
        self.generic_visit(node)
        for target in node.targets:
            self._bind(target)

    def _bind(self, target):
        for sub in ast.walk(target):
            if isinstance(sub, ast.Name):
                self.assigned[-1].add(sub.id)

    def visit_For(self, node):
        self.visit(node.iter)
        self._bind(node.target)
        for statement in node.body + node.orelse:
            self.visit(statement)

    # ---- operators ---------------------------------------------------------------------------
    def _statement_removal(self, node):
        if len(self.scope) == 0 and not isinstance(node, (ast.Expr, ast.Raise)):
            return   # module-level bindings: removing one is an import error
        if isinstance(node, ast.Assign):
            targets = node.targets
            simple = all(isinstance(t, ast.Name) for t in targets) or \
                all(isinstance(t, ast.Tuple) and all(isinstance(e, ast.Name) for e in t.elts) for t in targets)
            if simple:
                names = {sub.id for t in targets for sub in ast.walk(t) if isinstance(sub, ast.Name)}
                if not names <= self.assigned[-1]:
                    return   # a first binding: removing it is a NameError
        self.add(node, "delete", "pass")

    def visit_Expr(self, node):
        if id(node) in self.skip:
            return
        if isinstance(node.value, ast.Call):
            self._statement_removal(node)
        self.generic_visit(node)

    def visit_AugAssign(self, node):
        self.add(node, "delete", "pass")
        new = BINOP.get(type(node.op))
        if new is not None:
            mutated = copy.deepcopy(node)
            mutated.op = new()
            self.add(node, "augassign", mutated)
        self.generic_visit(node)

    def visit_Raise(self, node):
        self._statement_removal(node)
        self.generic_visit(node)

    def visit_Return(self, node):
        if node.value is not None and not (isinstance(node.value, ast.Constant) and node.value.value is None):
            self.add(node, "return", "return None")
        self.generic_visit(node)

    def visit_Break(self, node):
        self.add(node, "break", "continue")

    def visit_Continue(self, node):
        self.add(node, "continue", "break")

    def visit_BinOp(self, node):
        new = BINOP.get(type(node.op))
        if new is not None:
            mutated = copy.deepcopy(node)
            mutated.op = new()
            self.add(node, "binop", mutated)
        self.generic_visit(node)

    def visit_Compare(self, node):
        for i, op in enumerate(node.ops):
            new = COMPARE.get(type(op))
            if new is not None:
                mutated = copy.deepcopy(node)
                mutated.ops[i] = new()
                self.add(node, "compare", mutated)
        self.generic_visit(node)

    def visit_BoolOp(self, node):
        mutated = copy.deepcopy(node)
        mutated.op = ast.Or() if isinstance(node.op, ast.And) else ast.And()
        self.add(node, "boolop", mutated)
        self.generic_visit(node)

    def visit_UnaryOp(self, node):
        if isinstance(node.op, (ast.USub, ast.Not, ast.Invert)):
            self.add(node, "unary", copy.deepcopy(node.operand))
        elif isinstance(node.op, ast.UAdd):
            self.add(node, "unary", ast.UnaryOp(ast.USub(), copy.deepcopy(node.operand)))
        self.generic_visit(node)

    def visit_Constant(self, node):
        if id(node) in self.skip:
            return
        value = node.value
        if isinstance(value, bool):
            self.add(node, "bool", ast.Constant(not value))
        elif isinstance(value, int):
            self.add(node, "number", ast.Constant(value + 1))
            self.add(node, "number", ast.Constant(value - 1))
        elif isinstance(value, float):
            self.add(node, "number", ast.Constant(value + 1.0))
        elif isinstance(value, str) and NAME_LIKE.match(value):
            self.add(node, "string", ast.Constant(value + "XX"))

    def visit_Call(self, node):
        args = node.args
        for i in range(len(args) - 1):
            a, b = args[i], args[i + 1]
            if isinstance(a, (ast.Starred, ast.Constant)) or isinstance(b, (ast.Starred, ast.Constant)) \
                    or ast.dump(a) == ast.dump(b):
                continue
            mutated = copy.deepcopy(node)
            mutated.args[i], mutated.args[i + 1] = mutated.args[i + 1], mutated.args[i]
            self.add(node, "swap", mutated)
        for argument in node.args + [k.value for k in node.keywords]:
            if isinstance(argument, ast.Constant) and isinstance(argument.value, str):
                self.skip.add(id(argument))
        self.generic_visit(node)


def _offsets(source_bytes):
    starts, position = [0], 0
    for line in source_bytes.splitlines(keepends=True):
        position += len(line)
        starts.append(position)
    return starts


def _is_expression(node):
    return isinstance(node, ast.expr)


def mutants_of(path, functions=None, root=REPO):
    """Every mutant of the file ``path`` (relative to ``root``), in source order; each checked to parse
    and to change the module's AST; a C file's (``.c``, ``.h``): :func:`c_mutants_of`."""
    rel = str(Path(path))
    if rel.endswith(C_SUFFIXES):
        return c_mutants_of(rel, functions, root)
    source_bytes = (root / rel).read_bytes()
    source = source_bytes.decode()
    tree = ast.parse(source)
    collector = _Collector(source, functions)
    collector.skip = _docstring_nodes(tree)
    collector.visit(tree)
    starts = _offsets(source_bytes)
    original_dump = ast.dump(tree)
    mutants, seen = [], {}
    for node, operator, replacement, function in collector.sites:
        start = starts[node.lineno - 1] + node.col_offset
        stop = starts[node.end_lineno - 1] + node.end_col_offset
        original = source_bytes[start:stop].decode()
        if isinstance(replacement, str):
            text = replacement
        else:
            text = ast.unparse(replacement)
            if _is_expression(node):
                text = f"({text})"
        mutant = Mutant(rel, function, operator, node.lineno, start, stop, original, text)
        mutated = mutant.apply(source_bytes)
        try:
            mutated_dump = ast.dump(ast.parse(mutated))
        except SyntaxError as exc:
            raise RuntimeError(f"mutant does not parse: {mutant.describe()}: {exc}") from None
        if mutated_dump == original_dump:
            continue   # e.g. swapping two equal arguments
        base = f"{rel}::{function}::{operator}::{' '.join(original.split())}->{' '.join(text.split())}"
        seen[base] = seen.get(base, 0) + 1
        mutant.key = f"{base}#{seen[base]}"
        mutants.append(mutant)
    return mutants


# ---------------------------------------------------------------------------------------------
# mutants of C (the native FMUs' runtime and plumbing): by text, one line at a time
# ---------------------------------------------------------------------------------------------

C_SUFFIXES = (".c", ".h")
#: binary operators, written with a space either side (the sources' style: a pointer's ``*``, a unary
#: minus, ``->``, ``<<`` in ``#include <...>`` are not); longest first
C_BINARY = {"<=": "<", ">=": ">", "==": "!=", "!=": "==", "<": "<=", ">": ">=",
            "&&": "||", "||": "&&", "+=": "-=", "-=": "+=", "*=": "/=", "/=": "*=", "|=": "&=", "&=": "|=",
            "<<": ">>", ">>": "<<", "+": "-", "-": "+", "*": "/", "/": "*", "&": "|", "|": "&"}
C_OPERATOR_NAME = {"<=": "relational", ">=": "relational", "==": "relational", "!=": "relational",
                   "<": "relational", ">": "relational", "&&": "logical", "||": "logical",
                   "+=": "assign", "-=": "assign", "*=": "assign", "/=": "assign", "|=": "assign", "&=": "assign",
                   "<<": "bitwise", ">>": "bitwise", "&": "bitwise", "|": "bitwise",
                   "+": "arithmetic", "-": "arithmetic", "*": "arithmetic", "/": "arithmetic"}
_C_BINARY_RE = re.compile(r"(?<=\s)(" + "|".join(re.escape(k) for k in sorted(C_BINARY, key=len, reverse=True))
                          + r")(?=\s)")
_C_NUMBER_RE = re.compile(r"(?<![\w.])(0[xX][0-9a-fA-F]+|\d+\.\d*(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+|\d+)([uUlL]*)"
                          r"(?![\w.])")
_C_TYPES = {"int", "char", "double", "float", "long", "short", "unsigned", "signed", "void", "size_t", "const",
            "static", "struct", "enum", "union", "typedef", "extern", "inline", "FILE", "uint8_t", "uint16_t",
            "uint32_t", "uint64_t", "int32_t", "int64_t", "intptr_t", "uintptr_t", "ptrdiff_t", "va_list", "register",
            "volatile", "_Bool", "bool"}
#: a declaration by a type name of the project's or FMI's: ``Json j;``, ``RtText *t = ...``, ``fmi2Real x, y;``
_C_NAMED_TYPE_DECLARATION = re.compile(r"^(?:[A-Z]\w*|fmi[23]\w*)\s+[*\s]*\w+\s*(?:=|;|,|\[)")
_C_CONTROL = ("if", "else", "for", "while", "do", "switch", "case", "default", "return", "goto")


def _c_lines(source):
    """``[(line, code, text, skipped, function)]``: ``code`` is the line with comments and the insides of
    string and character literals blanked (``\\x01``), ``text`` the line without its comments (for keys);
    ``skipped``: a preprocessor line (or its continuation) or one with no code; ``function``: the name of
    the C function the line is in, or ``<file>``."""
    out = []
    in_comment = False
    in_directive = False
    depth, current, candidate = 0, None, None
    for line in source.split("\n"):
        directive = in_directive or (not in_comment and line.lstrip().startswith("#"))
        in_directive = directive and line.rstrip().endswith("\\")
        kinds = []   # per character: c(ode), m (comment), s (inside a literal)
        k, state = 0, "comment" if in_comment else "code"
        while k < len(line):
            ch = line[k]
            if state == "comment":
                if line.startswith("*/", k):
                    kinds += "mm"
                    k += 2
                    state = "code"
                    continue
                kinds.append("m")
            elif state in ("string", "char"):
                if ch == "\\" and k + 1 < len(line):
                    kinds += "ss"
                    k += 2
                    continue
                if ch == ('"' if state == "string" else "'"):
                    kinds.append("c")
                    state = "code"
                else:
                    kinds.append("s")
            elif line.startswith("/*", k):
                kinds += "mm"
                k += 2
                state = "comment"
                continue
            elif line.startswith("//", k):
                kinds += "m" * (len(line) - k)
                break
            else:
                kinds.append("c")
                if ch in "\"'":
                    state = "string" if ch == '"' else "char"
            k += 1
        in_comment = state == "comment"
        code = "".join(ch if kind == "c" else "\x01" for ch, kind in zip(line, kinds))
        text = "".join(" " if kind == "m" else ch for ch, kind in zip(line, kinds))
        function = current
        if not directive:
            for k, ch in enumerate(code):
                if ch == "(" and depth == 0 and candidate is None and current is None:
                    found = re.search(r"(\w+)\s*$", code[:k])
                    candidate = found.group(1) if found else None
                elif ch == "{":
                    if depth == 0 and candidate is not None:
                        current = candidate
                        function = function or current
                    depth += 1
                elif ch == "}":
                    depth -= 1
                    if depth == 0:
                        current = candidate = None
                elif ch == ";" and depth == 0:
                    candidate = None
        skipped = directive or not code.replace("\x01", "").strip()
        out.append((line, code, text, skipped, function or "<file>"))
    return out


def _c_declaration(code):
    text = code.strip()
    first = re.match(r"\w+", text)
    if first and first.group(0) in _C_TYPES:
        return True
    return bool(_C_NAMED_TYPE_DECLARATION.match(text))


def _c_matching_paren(code, open_at):
    depth = 0
    for k in range(open_at, len(code)):
        if code[k] == "(":
            depth += 1
        elif code[k] == ")":
            depth -= 1
            if depth == 0:
                return k
    return None


def _c_number(text, suffix):
    """The alternatives of a C number literal (integers n -> n + 1, and 1 -> 0; a float x -> x + 1)."""
    if text[:2] in ("0x", "0X"):
        value = int(text, 16)
        digits = f"{value + 1:x}" if text[2:] == text[2:].lower() else f"{value + 1:X}"
        return [text[:2] + digits + suffix]
    if re.fullmatch(r"\d+", text):
        if len(text) > 1 and text.startswith("0"):
            return []   # octal: none in the sources
        value = int(text)
        return [f"{value + 1}{suffix}"] + ([f"0{suffix}"] if value == 1 else [])
    return [repr(float(text) + 1.0) + suffix]


def _c_sites(line, code, previous):
    """``[(operator, start, stop, replacement)]`` of one line (offsets in the line)."""
    sites = []
    declaration = _c_declaration(code)
    for match in _C_BINARY_RE.finditer(code):
        op = match.group(1)
        sites.append((C_OPERATOR_NAME[op], match.start(), match.end(), C_BINARY[op]))
    brackets = [(m.start(), m.end()) for m in re.finditer(r"\[[^\]]*\]", code)] if declaration else []
    for match in _C_NUMBER_RE.finditer(code):
        if any(a <= match.start() < b for a, b in brackets):
            continue   # an array's size in a declaration
        for text in _c_number(match.group(1), match.group(2)):
            sites.append(("number", match.start(), match.end(), text))
    for match in re.finditer(r"\bif\s*\(", code):
        close = _c_matching_paren(code, match.end() - 1)
        if close is not None:
            condition = line[match.end():close]
            sites.append(("negate", match.end(), close, f"!({condition})"))
    for match in re.finditer(r"\breturn\b([^;]*);", code):
        value = line[match.start(1):match.end(1)].strip()
        if value and value != "NULL":
            sites.append(("return", match.start(), match.end(), "return 1;" if value == "0" else "return 0;"))
    text = code.strip()
    first = re.match(r"\w+", text)
    previous = previous.strip()
    starts_statement = previous.endswith((";", "{", "}")) or previous == "else" or previous.endswith(" else") or \
        (re.match(r"(?:}\s*)?(?:if|for|while|else\s+if)\b", previous) is not None and previous.endswith(")"))
    if text.endswith(";") and not declaration and starts_statement and text.count("(") == text.count(")") \
            and not (first and first.group(0) in _C_CONTROL) and not text.startswith(("{", "}")):
        start = len(code) - len(code.lstrip())
        stop = code.rindex(";") + 1
        sites.append(("delete", start, stop, "{}"))
    return sites


def c_mutants_of(path, functions=None, root=REPO):
    """Every mutant of the C file ``path``, in source order: the operators above, on the code of each line
    that is neither a comment nor a preprocessor line; the key is ``file::function::operator::line->mutated
    line#k`` (the line's code, whitespace-collapsed, without comments: no line numbers)."""
    rel = str(Path(path))
    source_bytes = (root / rel).read_bytes()
    source = source_bytes.decode()
    starts = _offsets(source_bytes)
    mutants, seen = [], {}
    previous = ""
    for number, (line, code, text, skipped, function) in enumerate(_c_lines(source), 1):
        if skipped:
            continue
        if functions is None or any(fnmatch.fnmatchcase(function, p) for p in functions):
            for operator, start, stop, replacement in _c_sites(line, code, previous):
                mutated = line[:start] + replacement + line[stop:]
                line_start = starts[number - 1]
                mutant = Mutant(rel, function, operator, number, line_start, line_start + len(line.encode()),
                                line, mutated)
                after = text[:start] + replacement + text[stop:]
                base = f"{rel}::{function}::{operator}::{' '.join(text.split())}->{' '.join(after.split())}"
                seen[base] = seen.get(base, 0) + 1
                mutant.key = f"{base}#{seen[base]}"
                mutants.append(mutant)
        previous = code.replace("\x01", " ")
    return mutants


def c_function_names(path, root=REPO):
    """The function names :func:`c_mutants_of` gives the lines of the C file ``path`` (``<file>`` outside)."""
    return {function for *_, function in _c_lines((root / path).read_text())}


# ---------------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------------

def load_config():
    with open(CONFIG, "rb") as f:
        return tomllib.load(f)


def group_targets(config, group):
    """``[(path, selection, test arguments)]`` of ``group``; ``selection`` is for :func:`target_mutants`."""
    out = []
    for target in config["groups"][group]["targets"]:
        tests = config["tests"][target["tests"]] if isinstance(target["tests"], str) else target["tests"]
        out.append((target["path"], (target.get("functions"), target.get("sample")), tests))
    return out


def target_mutants(path, selection):
    """The mutants of a target: of the functions it names (all if none), and, if it asks for a sample
    of N, the N whose keys have the smallest SHA-256 (a fixed sample, independent of the order)."""
    functions, sample = selection
    mutants = mutants_of(path, functions)
    if sample is not None and sample < len(mutants):
        chosen = set(sorted((hashlib.sha256(m.key.encode()).hexdigest(), m.key) for m in mutants)[:sample])
        keys = {k for _, k in chosen}
        mutants = [m for m in mutants if m.key in keys]
    return mutants


def equivalent_keys():
    if not EQUIVALENT.is_file():
        return {}
    with open(EQUIVALENT, "rb") as f:
        data = tomllib.load(f)
    return {entry["key"]: entry["reason"] for entry in data.get("equivalent", [])}


# ---------------------------------------------------------------------------------------------
# the runner
# ---------------------------------------------------------------------------------------------

def copy_tree(destination):
    """A scratch copy of the repository's working tree (sources, tests, config; no .git, no build)."""
    if destination.exists():
        shutil.rmtree(destination)
    ignore = shutil.ignore_patterns(".git", "build", "out", "__pycache__", ".pytest_cache", ".hypothesis",
                                    "*.egg-info", ".ci-venv", "mutants", "figures")
    shutil.copytree(REPO, destination, ignore=ignore)


def _child_environment(tree):
    os.environ["PYTHONPATH"] = str(tree)
    os.environ["PYTHONDONTWRITEBYTECODE"] = "1"
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    sys.dont_write_bytecode = True
    os.chdir(tree)
    sys.path.insert(0, str(tree))
    sys.path.insert(0, str(tree / "tools"))


def _fork(function, log_path, *args):
    """Run ``function(*args)`` in a forked child (own process group, output to ``log_path``); return its pid."""
    pid = os.fork()
    if pid == 0:
        code = 3
        try:
            os.setpgid(0, 0)
            fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(fd, 1)
            os.dup2(fd, 2)
            code = function(*args)
        except BaseException:
            import traceback
            traceback.print_exc()
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code if isinstance(code, int) else 3)
    return pid


def _wait(pid, timeout):
    """Exit code of the child, or None if it timed out (it is then killed with its process group)."""
    deadline = time.monotonic() + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status)
        if time.monotonic() > deadline:
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(pid, 0)
            return None
        time.sleep(0.02)


def _prepare_fmus(tree, cache):
    """Child: build the clean FMUs (two-link and robot) and the shim into ``cache``."""
    _child_environment(tree)
    import ansftsmc.build as build
    import ansftsmc.robots as robots
    import fmu_build.python.build as backend
    assert build.ROOT == tree, (build.ROOT, tree)
    cache.mkdir(parents=True, exist_ok=True)
    shim, problem = backend._compile_shim(cache, "shim")
    if shim is None:
        print(problem)
        return 3
    lean = {"log": lambda *_: None, "self_contained": False}   # (see mutation_support.install)
    build.build_all(cache, force=True, **lean)
    robots.build_robot(robots.ROBOT_DIR / "paper_two_link.urdf", cache, name="Paper", **lean)
    robots.build_robot(robots.ROBOT_DIR / "ur5.urdf", cache, name="UR5", **lean)
    # the test robots of tests/test_model_structure.py (same names as its ROBOTS)
    robots.build_robot(tree / "tests" / "robots" / "two_arms.urdf", cache, name="TwoArms", **lean)
    robots.build_robot(tree / "tests" / "robots" / "spatial_branch.urdf", cache, name="Branch", **lean)
    return 0


#: a child's exit codes beside pytest's: a mutant neither killed nor survived
EXIT = {"invalid": 99, "stillborn": 98, "identical": 97}
STATUS_OF_EXIT = {code: status for status, code in EXIT.items()}
#: the statuses that count neither as killed nor as survived (not in the score)
NOT_SCORED = ("invalid", "stillborn", "identical")


def _run_tests(tree, tests, basetemp, mutated, cache):
    """Child: run ``tests`` with pytest on ``tree`` (where ``mutated``, if any, is the mutated file)."""
    _child_environment(tree)
    os.environ["MUTATION_FMU_CACHE"] = str(cache) if cache else ""
    os.environ["MUTATION_FILE"] = mutated or ""
    import mutation_support
    c_mutant = bool(mutated) and mutated.endswith(C_SUFFIXES)
    if c_mutant:
        found = mutation_support.c_precheck(tree, mutated, (REPO / mutated).read_bytes())
        if found is not None:
            return EXIT[found]
    mutation_support.install(tree, cache, mutated)
    if c_mutant:
        mutation_support.watch_c(tree, mutated)
    import pytest
    code = pytest.main(list(tests) + ["-x", "-q", "-p", "no:cacheprovider", f"--basetemp={basetemp}",
                                      "-W", "ignore::pytest.PytestUnraisableExceptionWarning"])
    if c_mutant and mutation_support.STILLBORN:
        print("MUTATION STILLBORN:", "; ".join(mutation_support.STILLBORN))
        return EXIT["stillborn"]
    if c_mutant and code == 0 and not mutation_support.REACHED:
        mutation_support.INVALID.append(f"no library the tests built was compiled from the mutated {mutated}")
    if mutation_support.INVALID:
        print("MUTATION INVALID:", "; ".join(mutation_support.INVALID))
        return EXIT["invalid"]
    return int(code)


def _first_failure(log_path):
    try:
        text = Path(log_path).read_text(errors="replace")
    except OSError:
        return ""
    for line in text.splitlines():
        if line.startswith(("FAILED ", "ERROR ")):
            return line.split(" - ")[0]
    for line in text.splitlines():
        if "error" in line.lower() and "collect" in line.lower():
            return line.strip()[:200]
    return ""


def _preimport(names):
    for name in names:
        try:
            importlib.import_module(name)
        except Exception as exc:   # noqa: BLE001 - a missing optional library only costs time
            print(f"note: could not pre-import {name}: {exc}", file=sys.stderr)


def run_group(group, files=None, jobs=1, limit=None, keys=None, resume=True):
    config = load_config()
    targets = [t for t in group_targets(config, group) if files is None or t[0] in files]
    if not targets:
        raise SystemExit(f"no targets for group {group} (files {files})")
    for name in ("project",):
        if any(m in sys.modules for m in ("ansftsmc", "fmu_common", "fmu_controller", "fmu_plant")):
            raise SystemExit(f"the {name}'s modules must not be imported by the runner")
    _preimport(config["runner"]["preimport"])
    for name in ("ansftsmc", "fmu_common", "fmu_controller", "fmu_plant", "fmu_trajectory", "cosim"):
        assert name not in sys.modules, f"pre-importing the libraries imported the project's {name}"
    work = Path(config["runner"].get("workdir", "/tmp/ansftsmc_mutation")) / group
    work.mkdir(parents=True, exist_ok=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    results_path = RESULTS / f"{group}.jsonl"
    done = {}
    if resume and results_path.is_file():
        for line in results_path.read_text().splitlines():
            record = json.loads(line)
            done[record["key"]] = record
    needs_fmus = config["groups"][group].get("fmus", False)
    trees = []
    for slot in range(jobs):
        tree = work / f"tree{slot}"
        copy_tree(tree)
        trees.append(tree)
    cache = None
    if needs_fmus:
        cache = work / "fmu_cache"
        if cache.exists():
            shutil.rmtree(cache)
        started = time.monotonic()
        code = _wait(_fork(_prepare_fmus, work / "prepare.log", trees[0], cache), 900)
        if code != 0:
            raise SystemExit(f"building the clean FMUs failed; see {work / 'prepare.log'}")
        print(f"clean FMUs built in {time.monotonic() - started:.1f} s", flush=True)

    # baselines: each target's tests pass on the clean tree; their time sets the mutants' timeout
    baseline = {}
    for path, functions, tests in targets:
        key = tuple(tests)
        if key in baseline:
            continue
        started = time.monotonic()
        log = work / "baseline.log"
        code = _wait(_fork(_run_tests, log, trees[0], tests, work / "bt", None, cache), 1800)
        elapsed = time.monotonic() - started
        if code != 0:
            raise SystemExit(f"baseline of {path} failed (exit {code}); see {log}")
        baseline[key] = elapsed
        print(f"baseline {path}: {elapsed:.1f} s ({' '.join(tests)})", flush=True)

    pending, queued = [], set()
    for path, functions, tests in targets:
        for mutant in target_mutants(path, functions):
            if keys is not None and mutant.key not in keys:
                continue
            if mutant.key in queued:
                continue   # selected by two targets of the file (a sample and a set of functions)
            queued.add(mutant.key)
            if resume and mutant.key in done and done[mutant.key]["status"] != "invalid":
                continue
            pending.append((mutant, tests))
    if limit is not None:
        pending = pending[:limit]
    print(f"{group}: {len(pending)} mutants to run ({len(done)} already recorded)", flush=True)

    free = list(range(jobs))
    running = {}   # pid -> (slot, mutant, tests, started, log)
    out = open(results_path, "a")
    count = 0

    def finish(pid, code):
        nonlocal count
        slot, mutant, tests, started, log = running.pop(pid)
        tree = trees[slot]
        (tree / mutant.path).write_bytes((REPO / mutant.path).read_bytes())   # restore
        elapsed = time.monotonic() - started
        if code is None:
            status = "timeout"
        elif code == 0:
            status = "survived"
        elif code in STATUS_OF_EXIT:
            status = STATUS_OF_EXIT[code]
        elif code in (1, 2):
            status = "killed"
        elif code < 0 and mutant.path.endswith(C_SUFFIXES):
            status = "crashed"   # a C mutant's library crashed the tests' process (e.g. SIGSEGV): killed
        else:
            status = f"error{code}"
        record = {"key": mutant.key, "status": status, "path": mutant.path, "line": mutant.line,
                  "function": mutant.function, "operator": mutant.operator, "original": mutant.original,
                  "mutant": mutant.text, "killed_by": _first_failure(log) if status == "killed"
                  else f"signal {-code}" if status == "crashed" else "",
                  "seconds": round(elapsed, 2)}
        out.write(json.dumps(record) + "\n")
        out.flush()
        count += 1
        mark = {"killed": ".", "crashed": "C", "survived": "S", "timeout": "T", "invalid": "I", "stillborn": "B",
                "identical": "="}.get(status, "E")
        print(f"[{count}/{len(pending)}] {mark} {elapsed:5.1f}s {mutant.describe()}", flush=True)
        free.append(slot)

    queue = list(pending)
    deadlines = {}
    try:
        while queue or running:
            while queue and free:
                mutant, tests = queue.pop(0)
                slot = free.pop(0)
                tree = trees[slot]
                source = (REPO / mutant.path).read_bytes()
                (tree / mutant.path).write_text(mutant.apply(source))
                log = work / f"mutant{slot}.log"
                pid = _fork(_run_tests, log, tree, tests, work / f"t{slot}", mutant.path, cache)
                running[pid] = (slot, mutant, tests, time.monotonic(), log)
                deadlines[pid] = time.monotonic() + 2.0 * baseline[tuple(tests)] + 30.0
            for pid in list(running):
                done_pid, status = os.waitpid(pid, os.WNOHANG)
                if done_pid:
                    finish(pid, os.waitstatus_to_exitcode(status))
                elif time.monotonic() > deadlines[pid]:
                    try:
                        os.killpg(pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
                    os.waitpid(pid, 0)
                    finish(pid, None)
            time.sleep(0.02)
    finally:
        for pid in list(running):
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        out.close()


# ---------------------------------------------------------------------------------------------
# reporting
# ---------------------------------------------------------------------------------------------

def latest_results(group):
    path = RESULTS / f"{group}.jsonl"
    records = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            record = json.loads(line)
            records[record["key"]] = record
    return records


def report(groups, markdown=False):
    config = load_config()
    equivalent = equivalent_keys()
    rows = []
    totals = [0] * 7
    lines = []
    for group in groups:
        keys = {m.key for path, selection, _ in group_targets(config, group) for m in target_mutants(path, selection)}
        results = latest_results(group)
        total = len(keys)
        statuses = {k: results[k]["status"] for k in keys if k in results}
        killed = sum(1 for s in statuses.values() if s in ("killed", "timeout", "crashed"))
        survived = [k for k, s in statuses.items() if s == "survived"]
        eq = [k for k in survived if k in equivalent]
        open_ = [k for k in survived if k not in equivalent]
        stillborn = sum(1 for s in statuses.values() if s == "stillborn")
        identical = sum(1 for s in statuses.values() if s == "identical")
        not_run = total - len(statuses)
        other = [k for k, s in statuses.items()
                 if s not in ("killed", "timeout", "crashed", "survived", "stillborn", "identical")]
        row = (total, killed, len(eq), identical, len(open_), stillborn, not_run + len(other))
        rows.append((group, *row))
        for i, v in enumerate(row):
            totals[i] += v
        for k in sorted(open_, key=lambda k: (results[k]["path"], results[k]["line"], k)):
            r = results[k]
            lines.append(f"SURVIVED {r['path']}:{r['line']} [{r['operator']}] {' '.join(r['original'].split())[:100]}"
                         f"  ->  {' '.join(r['mutant'].split())[:100]}\n    key = {json.dumps(k)}")
        for k in other:
            lines.append(f"{statuses[k].upper()} {k}")
    stale = [k for k in equivalent if not any(k in latest_results(g) for g in config["groups"])]
    header = ("| group | mutants | killed | equivalent | same object code | surviving | stillborn | not run"
              " | killed / total | killed / non-equivalent |")
    print(header)
    print("|" + "---|" * 10)
    for group, total, killed, eq, identical, open_, stillborn, not_run in rows + [("**all**", *totals)]:
        run = total - not_run - stillborn - identical     # stillborn and identical mutants are not scored
        score = f"{100 * killed / run:.1f} %" if run else "-"
        score_ne = f"{100 * killed / (run - eq):.1f} %" if run - eq else "-"
        print(f"| {group} | {total} | {killed} | {eq} | {identical} | {open_} | {stillborn} | {not_run}"
              f" | {killed}/{run} = {score} | {killed}/{run - eq} = {score_ne} |")
    if not markdown:
        print()
        print("\n".join(lines))
        for k in stale:
            print(f"note: equivalent entry matches no recorded mutant: {k}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_list = sub.add_parser("list", help="count (or print) the mutants of groups")
    p_list.add_argument("groups", nargs="*")
    p_list.add_argument("--print", action="store_true", help="print every mutant")
    p_run = sub.add_parser("run", help="run the mutants of a group")
    p_run.add_argument("group")
    p_run.add_argument("--file", action="append", help="only this target file (repeatable)")
    p_run.add_argument("--jobs", type=int, default=1)
    p_run.add_argument("--limit", type=int)
    p_run.add_argument("--key", action="append", help="only the mutant with this key (repeatable)")
    p_run.add_argument("--rerun", action="store_true", help="run mutants already recorded again")
    p_run.add_argument("--rerun-survivors", action="store_true", help="run again the mutants recorded as surviving")
    p_report = sub.add_parser("report", help="scores and surviving mutants")
    p_report.add_argument("groups", nargs="*")
    p_report.add_argument("--markdown", action="store_true", help="only the score table")
    args = parser.parse_args(argv)
    config = load_config()
    if args.command == "list":
        for group in args.groups or list(config["groups"]):
            distinct = set()
            for path, selection, tests in group_targets(config, group):
                mutants = target_mutants(path, selection)
                distinct.update(m.key for m in mutants)
                counts = {}
                for m in mutants:
                    counts[m.operator] = counts.get(m.operator, 0) + 1
                print(f"{group:10s} {path:45s} {len(mutants):5d}  "
                      + " ".join(f"{k}={v}" for k, v in sorted(counts.items())))
                if args.print:
                    for m in mutants:
                        print("    " + m.describe())
            print(f"{group:10s} {'total':45s} {len(distinct):5d}  (distinct: a mutant selected by two targets counts once)")
    elif args.command == "run":
        keys = set(args.key) if args.key else None
        if args.rerun_survivors:
            keys = {k for k, r in latest_results(args.group).items() if r["status"] == "survived"}
        run_group(args.group, args.file, args.jobs, args.limit, keys,
                  resume=not (args.rerun or args.rerun_survivors or args.key))
    else:
        report(args.groups or list(config["groups"]), args.markdown)


if __name__ == "__main__":
    main()
