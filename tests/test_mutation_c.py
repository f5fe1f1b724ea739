"""The C operators of tools/mutation.py (the native FMUs' runtime and plumbing): they mutate code only (no
comment, string, character or preprocessor line), one line each, and a mutant's key does not depend on
line numbers (a stopped run resumes, an equivalent entry stays valid, when lines move)."""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))

import mutation  # noqa: E402

SOURCE = r'''/* a comment: if (a < b) return 1; x = y + z; */
#include <stdio.h>
#define TWICE(x) ((x) * 2)
#define LONG(x) \
    if (x > 0) x = 1

static int limit = 3;

static int clamp(const char *s, int n, double *out) {
    int k = 0;   /* if (k < 1) */
    char *p = NULL;
    if (n < limit && s[0] != '<') {
        out[k] = out[k] * 2.0;
    }
    puts("a < b && c");
    k += n;
    return k - 1;
}
'''


def _mutants(tmp_path, text=SOURCE):
    (tmp_path / "x.c").write_text(text)
    return mutation.mutants_of("x.c", root=tmp_path)


def test_c_mutants_are_of_code_only_one_line_each(tmp_path):
    mutants = _mutants(tmp_path)
    lines = SOURCE.split("\n")
    # nothing in the comment, the preprocessor lines (with a continuation), or a string's " < "
    assert {m.line for m in mutants} == {7, 10, 12, 13, 15, 16, 17}
    for m in mutants:
        assert m.original == lines[m.line - 1] and "\n" not in m.text
        assert m.text != m.original
    got = {(m.line, m.operator, m.text.strip()) for m in mutants}
    assert (12, "relational", "if (n <= limit && s[0] != '<') {") in got
    assert (12, "logical", "if (n < limit || s[0] != '<') {") in got
    assert (12, "negate", "if (!(n < limit && s[0] != '<')) {") in got
    assert (13, "arithmetic", "out[k] = out[k] / 2.0;") in got
    assert (13, "number", "out[k] = out[k] * 3.0;") in got
    assert (13, "delete", "{}") in got and (15, "delete", "{}") in got and (16, "delete", "{}") in got
    assert (16, "assign", "k -= n;") in got
    assert (17, "return", "return 0;") in got and (17, "arithmetic", "return k + 1;") in got
    assert (17, "number", "return k - 2;") in got and (17, "number", "return k - 0;") in got
    assert (7, "number", "static int limit = 4;") in got
    # a declaration is not deleted, a pointer's * is not an operator, a string's text is not mutated
    assert not any(m.operator == "delete" and m.line in (7, 10, 11) for m in mutants)
    assert not any(m.line == 11 for m in mutants)
    assert not any(m.line == 15 and m.operator != "delete" for m in mutants)
    assert {m.function for m in mutants} == {"<file>", "clamp"}


def test_c_keys_do_not_depend_on_line_numbers_and_are_unique(tmp_path):
    keys = [m.key for m in _mutants(tmp_path)]
    assert len(keys) == len(set(keys))
    moved = [m.key for m in _mutants(tmp_path, "/* moved down */\n\n" + SOURCE)]
    assert moved == keys
    assert "x.c::clamp::relational::if (n < limit && s[0] != '<') {->if (n <= limit && s[0] != '<') {#1" in keys


def test_the_native_c_files_have_mutants_in_their_functions():
    for name in ("native_rt.c", "native_plumbing.h", "native_rt.h", "native_fmi2.c", "native_fmi3.c"):
        path = f"fmu_build/native/c/{name}"
        mutants = mutation.mutants_of(path)
        assert mutants and len({m.key for m in mutants}) == len(mutants), name
        assert any(m.function != "<file>" for m in mutants), name
