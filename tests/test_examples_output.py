"""The output blocks of the tutorials are what the examples print.

Each block marked ``<!-- output: examples/NAME.py -->`` in ``docs/`` is
compared with a fresh run of its script (``docs/check_examples.py``: words and
integers equal, decimals to a relative 1e-6 or one unit in the last printed
digit, timings not compared). The four examples take about 1-3 s each with a
warm numba cache, so this runs in the normal suite.

On drift, regenerate the blocks with ``python docs/check_examples.py --write``
(and read the prose around them: it may describe the old numbers).
"""

import importlib.util
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
_spec = importlib.util.spec_from_file_location("check_examples", DOCS / "check_examples.py")
check_examples = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check_examples)

BLOCKS = check_examples.find_blocks()
_RUNS = {}


def _output(block):
    key = (block.script, tuple(block.args))
    if key not in _RUNS:
        _RUNS[key] = check_examples.run(block.script, block.args, timeout=300)[0]
    return _RUNS[key]


def test_every_tutorial_output_block_is_marked():
    marked = {b.page.name for b in BLOCKS}
    for page in sorted((DOCS / "tutorials").glob("*.md")):
        if "## Output" in page.read_text(encoding="utf-8"):
            assert page.name in marked, f"{page}: an '## Output' section without an <!-- output: ... --> block"


# the examples that take longest (the drift sets and the comparisons) run with the long tests
_LONG_PAGES = ("docs/drift.md", "docs/tutorials/compare.md")


@pytest.mark.parametrize("block", [pytest.param(b, marks=pytest.mark.long) if b.where.split(":")[0] in _LONG_PAGES
                                   else b for b in BLOCKS], ids=[b.where for b in BLOCKS])
def test_output_block_matches_the_example(block):
    if "URDFArm" in (check_examples.ROOT / block.script).read_text(encoding="utf-8"):
        pytest.importorskip("pinocchio", reason="the example needs the extra 'robots' (Pinocchio)")
    problems = check_examples.compare(block.text, _output(block), block.rtol, block.timing_columns)
    assert not problems, (f"{block.where}: the block differs from what {block.script} prints "
                          "(regenerate: python docs/check_examples.py --write):\n" + "\n".join(problems))


def test_compare_tolerances():
    cmp = check_examples.compare
    assert cmp("x = 0.12345", "x = 0.12345") == []
    assert cmp("x = 0.12345", "x =   0.12346") == []  # one unit in the last printed digit
    assert cmp("x = 0.12345", "x = 0.12347") != []
    assert cmp("n = 2161", "n = 2162") != []  # integers exact
    assert cmp("wall time 4.12 s", "wall time 0.31 s") == []  # timings masked
    assert cmp("1 s at 1 kHz", "2 s at 1 kHz") != []  # an integer duration is a parameter
    assert cmp("a True", "a False") != []
    assert cmp("one\ntwo", "one") != []
    table = " rows  value  wall s\n   25  1.000  0.0165"
    assert cmp(table, table.replace("0.0165", "0.3900"), timing_columns=["wall s"]) == []
    assert cmp(table, table.replace("1.000", "1.500"), timing_columns=["wall s"]) != []
    assert cmp("v 1.43e-08", "v 1.44e-08") == [] and cmp("v 1.43e-08", "v 1.46e-08") != []
