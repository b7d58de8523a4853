"""Shared test settings.

``SETMEMBERSHIP_LONG_TESTS=1`` selects the long runs: tests marked ``long``
run only then, and :func:`examples` gives their larger hypothesis budgets.
"""

import os

import pytest

LONG_TESTS = os.environ.get("SETMEMBERSHIP_LONG_TESTS", "") not in ("", "0")


def examples(short, long):
    """``max_examples`` for hypothesis: ``short`` by default, ``long`` with ``SETMEMBERSHIP_LONG_TESTS=1``."""
    return long if LONG_TESTS else short


def pytest_collection_modifyitems(config, items):
    if LONG_TESTS:
        return
    skip = pytest.mark.skip(reason="long run: set SETMEMBERSHIP_LONG_TESTS=1")
    for item in items:
        if "long" in item.keywords:
            item.add_marker(skip)
