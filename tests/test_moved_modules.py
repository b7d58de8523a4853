"""Old import paths keep working after the package was reorganised, each with a DeprecationWarning."""

import importlib
import subprocess
import sys

import pytest

MOVED = [("setmembership._small_lp", "setmembership.lp.dense"),
         ("setmembership._scipy", "setmembership.lp.highs"),
         ("setmembership._parallelotope_kernels", "setmembership.kernels.parallelotope"),
         ("setmembership._vertex_kernels", "setmembership.kernels.vertex"),
         ("setmembership.paper", "setmembership.experiments.paper"),
         ("setmembership.robot", "setmembership.experiments.robot"),
         ("setmembership.compare", "setmembership.experiments.compare")]


@pytest.mark.parametrize("old, new", MOVED)
def test_old_module_path_is_the_new_module_and_warns(old, new):
    code = (f"import warnings; warnings.simplefilter('error', DeprecationWarning)\n"
            f"try:\n    import {old}\nexcept DeprecationWarning as w:\n    print('warned', w)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("warned") and new in proc.stdout
    with pytest.warns(DeprecationWarning):
        sys.modules.pop(old, None)
        mod = importlib.import_module(old)
    assert mod is importlib.import_module(new)


def test_public_paths_are_kept():
    from setmembership import kernels, sets
    from setmembership.kernels import MIN_VOLUME, ud_update  # noqa: F401
    from setmembership.sets import Box, Ellipsoid, Polytope  # noqa: F401

    assert kernels.ud_update is kernels.ellipsoid.ud_update
    assert kernels._packed_update is kernels.ellipsoid._packed_update  # the estimators' entry points too
    assert sets.Box is sets.box.Box


def test_drift_set_old_names_warn():
    from setmembership import _validation
    from setmembership.sets import as_drift_set

    with pytest.warns(DeprecationWarning, match="sets.as_drift_set"):
        assert _validation.as_drift_set is as_drift_set


def test_no_import_circle_between_sets_and_validation():
    # the argument checks sit below the sets: no import of the sets in _validation outside the
    # deprecated-name hook (the former circle sets <-> _validation)
    import ast
    import inspect

    from setmembership import _validation

    tree = ast.parse(inspect.getsource(_validation))
    hook = next(f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == "__getattr__")
    inside_hook = {id(n) for n in ast.walk(hook)}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and id(node) not in inside_hook:
            assert not (node.module or "").startswith("sets"), ast.dump(node)


@pytest.mark.parametrize("name", ["identify", "IdentificationResult", "write_outputs", "render_report",
                                  "render_widths", "OUTPUT_FILES"])
def test_the_identify_jobs_old_names_warn(name):
    from setmembership import identification
    from setmembership.experiments import identify as job

    with pytest.warns(DeprecationWarning, match=f"experiments.identify.{name}"):
        assert getattr(identification, name) is getattr(job, name)
    with pytest.raises(AttributeError):
        identification.no_such_name  # noqa: B018
