"""tools/mutation.toml stays runnable: it reads as TOML 1.0, and every group's targets, selected functions
and tests exist (a broken file or a renamed test otherwise shows only when the next mutation run starts)."""
import ast
import fnmatch
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))

import mutation  # noqa: E402

CONFIG = mutation.load_config()


def qualified_names(path):
    """The qualified names the mutator's function patterns match (``Class.method``, ``<module>``; a C file's
    function names and ``<file>``)."""
    if path.endswith(mutation.C_SUFFIXES):
        return mutation.c_function_names(path)
    names = {"<module>"}

    def walk(node, scope):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                names.add(".".join(scope + [child.name]))
                walk(child, scope + [child.name])
            else:
                walk(child, scope)
    walk(ast.parse((ROOT / path).read_text()), [])
    return names


@pytest.mark.parametrize("group", sorted(CONFIG["groups"]))
def test_each_group_names_files_functions_and_tests_that_exist(group):
    for path, (functions, _), tests in mutation.group_targets(CONFIG, group):
        assert (ROOT / path).is_file(), path
        names = qualified_names(path)
        for pattern in functions or ():
            assert fnmatch.filter(names, pattern), f"{path}: no function matches {pattern!r}"
        for test in (t for t in tests if t.startswith("tests/")):    # not pytest's options and their values
            file, _, name = test.partition("::")
            assert (ROOT / file).is_file(), test
            if name:
                assert f"def {name.split('::')[-1].split('[')[0]}(" in (ROOT / file).read_text(), test
