"""The product's code stays within its limits: no function over 80 lines, none above cyclomatic
complexity 20 (radon's measure), no module over 1,000 lines.

The product is every .py file of the add-on (not tests/, benchmarks/, tools/: ``test_layers.addon_files``).
A function may go past a limit only with a comment on its ``def`` line, or on the line just above it,
that starts with ``# code-limits:`` and says why (a module: in its first five lines); the test reads
that marker. KNOWN_OFFENDERS lists functions being brought under the limits (empty since the edit pipeline, issue
22): never added to; the test fails on an entry that no longer offends, so the list only shrinks.
"""

import ast

import pytest
from ci_policy import skip_or_fail_in_ci
from test_layers import PACKAGE, addon_files

MAX_FUNCTION_LINES = 80
MAX_COMPLEXITY = 20
MAX_MODULE_LINES = 1000
MARKER = "# code-limits:"

# (module path, function name): the offenders of today, in operations/ (issue 22, the edit pipeline).
KNOWN_OFFENDERS = set()


def product_sources():
    """(path relative to the package, text) of every module of the product."""
    return [(path.relative_to(PACKAGE).as_posix(), path.read_text(encoding="utf-8"))
            for path in sorted(addon_files().values())]


def excused(lines, lineno):
    """Whether the ``def`` at `lineno` (1-based) carries the marker, with a reason after it."""
    for line in lines[max(0, lineno - 2):lineno]:
        _, found, reason = line.partition(MARKER)
        if found and reason.strip():
            return True
    return False


def long_functions(path, text):
    lines = text.splitlines()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            first = min([node.lineno, *(decorator.lineno for decorator in node.decorator_list)])
            length = node.end_lineno - node.lineno + 1
            if length > MAX_FUNCTION_LINES and not excused(lines, node.lineno) and not excused(lines, first):
                yield (path, node.name), f"{path}:{node.lineno} {node.name} has {length} lines"


def complex_functions(path, text):
    try:
        from radon.complexity import cc_visit
        from radon.visitors import Function
    except ImportError:
        skip_or_fail_in_ci("radon is not installed here (tools/requirements-*.txt install it)")
    lines = text.splitlines()
    for block in cc_visit(text):
        if isinstance(block, Function) and block.complexity > MAX_COMPLEXITY and not excused(lines, block.lineno):
            yield (path, block.name), f"{path}:{block.lineno} {block.name} has complexity {block.complexity}"


def offenders(finder):
    """(path, name) -> what `finder` says of each function of the product past its limit."""
    found = {}
    for path, text in product_sources():
        for key, words in finder(path, text):
            found.setdefault(key, []).append(words)
    return found


def unexcused(found):
    return sorted(words for key, said in found.items() if key not in KNOWN_OFFENDERS for words in said)


def test_no_function_over_80_lines():
    assert unexcused(offenders(long_functions)) == [], (
        "split these (or say why not, with a '# code-limits: why' comment on the def line)")


def test_no_function_above_complexity_20():
    assert unexcused(offenders(complex_functions)) == [], (
        "split these (or say why not, with a '# code-limits: why' comment on the def line)")


def test_every_known_offender_still_offends():
    found = {**offenders(long_functions), **offenders(complex_functions)}
    gone = sorted(f"{path} {name}" for path, name in KNOWN_OFFENDERS if (path, name) not in found)
    assert gone == [], "these are within the limits now: take them out of KNOWN_OFFENDERS"


@pytest.mark.parametrize("path, text", product_sources(), ids=[path for path, _ in product_sources()])
def test_no_module_over_1000_lines(path, text):
    lines = text.splitlines()
    if any(MARKER in line and line.partition(MARKER)[2].strip() for line in lines[:5]):
        return
    assert len(lines) <= MAX_MODULE_LINES, f"{path} has {len(lines)} lines: split it along its seams"


def test_the_marker_is_read(tmp_path):
    """A function past a limit with the marker and a reason is let through; without a reason it is not."""
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    with_reason = f"def long():  {MARKER} one table, read top to bottom\n{body}\n"
    without = f"def long():  {MARKER}\n{body}\n"
    assert list(long_functions("x.py", with_reason)) == []
    assert [key for key, _ in long_functions("x.py", without)] == [("x.py", "long")]


def test_a_function_above_complexity_20_is_found():
    branches = "\n".join(f"    if x == {i}:\n        return {i}" for i in range(MAX_COMPLEXITY))
    source = f"def branchy(x):\n{branches}\n    return -1\n"  # 20 decisions: complexity 21
    assert [key for key, _ in complex_functions("x.py", source)] == [("x.py", "branchy")]
    excused_source = source.replace("def branchy(x):", f"def branchy(x):  {MARKER} a table of cases")
    assert list(complex_functions("x.py", excused_source)) == []
