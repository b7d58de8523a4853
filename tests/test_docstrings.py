"""Every public name ships with a docstring that documents its signature.

A self-contained check (no numpydoc needed, so it always runs with the test
suite). It walks every public module of the package (no leading underscore in
any component of its name) and, for each name in the module's ``__all__``:

* the name exists (``__all__`` is not stale);
* a function (numba dispatchers included: their Python function is checked)
  has a docstring, and every parameter of its signature is documented: listed
  in a numpydoc ``Parameters`` section, or written as a literal (````name````,
  or a word inside a literal or ``:math:`` span) in the text; a ``Parameters``
  section lists no name that is not in the signature;
* a class has a docstring that documents the parameters of its ``__init__``
  (in the class docstring, as numpydoc asks, or in ``__init__``'s own), and
  every public method, class/static method and property defined in the class
  has a docstring (methods: with their parameters documented as above).

Constants (module data) cannot carry docstrings; their module must have one.
Names are checked once, in the module that defines them.
"""

import importlib
import inspect
import pkgutil
import re

import pytest

import setmembership

PACKAGE = "setmembership"

# Section headers of numpydoc docstrings and the ones whose entries document parameters.
_SECTION = re.compile(r"^\s*([A-Z][A-Za-z ]+)\n\s*-{3,}\s*$", re.M)
_PARAM_SECTIONS = {"Parameters", "Other Parameters", "Attributes", "Keyword Arguments"}
_LITERAL = re.compile(r"``(.+?)``|:math:`(.+?)`|`([^`]+?)`", re.S)


#: Former module paths that are now deprecated aliases of moved modules.
_ALIASES = {"setmembership.paper", "setmembership.robot", "setmembership.compare"}


def _public_modules():
    names = [PACKAGE]
    for info in pkgutil.walk_packages(setmembership.__path__, PACKAGE + "."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        if info.name in _ALIASES:  # a former path: the module it names is checked under its own name
            continue
        names.append(info.name)
    return sorted(names)


def _import(name):
    try:
        return importlib.import_module(name)
    except ImportError as exc:  # an optional dependency (an extra) is missing
        pytest.skip(f"{name} needs an optional dependency: {exc}")


def _unwrap(obj):
    """The Python function behind a numba dispatcher (or the object itself)."""
    py_func = getattr(obj, "py_func", None)
    return py_func if inspect.isfunction(py_func) else obj


def _sections(doc):
    """``{header: body}`` of the numpydoc sections of ``doc`` (``""`` for the summary part)."""
    doc = inspect.cleandoc(doc)
    out = {}
    marks = list(_SECTION.finditer(doc))
    out[""] = doc[: marks[0].start()] if marks else doc
    for i, m in enumerate(marks):
        end = marks[i + 1].start() if i + 1 < len(marks) else len(doc)
        out[m.group(1).strip()] = doc[m.end():end]
    return out


def _section_names_raw(body):
    """The entry lines (at the section's own indentation) of a section body."""
    lines = body.splitlines()
    indent = min((len(s) - len(s.lstrip()) for s in lines if s.strip()), default=0)
    return [s.strip() for s in lines if s.strip() and len(s) - len(s.lstrip()) == indent]


def _section_names(body):
    """Names documented by the entries of a Parameters-like section body."""
    names = set()
    lines = body.splitlines()
    indent = min((len(s) - len(s.lstrip()) for s in lines if s.strip()), default=0)
    for line in lines:
        if not line.strip() or len(line) - len(line.lstrip()) != indent:
            continue
        head = line.strip().split(" : ")[0]
        for part in head.split(","):
            part = part.strip().lstrip("*")
            if re.fullmatch(r"[A-Za-z_]\w*", part):
                names.add(part)
    return names


def _documented_names(doc):
    secs = _sections(doc)
    listed = set()
    for header in _PARAM_SECTIONS & secs.keys():
        listed |= _section_names(secs[header])
    words = set()
    for m in _LITERAL.finditer(inspect.cleandoc(doc)):
        text = next(g for g in m.groups() if g is not None)
        words |= set(re.findall(r"[A-Za-z_]\w*", text.replace("\\", " ")))
    return listed, words, "Parameters" in secs, _section_names(secs.get("Parameters", ""))


def _signature_problems(func, doc, label, skip_first=False):
    """Problems with how ``doc`` documents the signature of ``func``."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    params = list(sig.parameters.values())
    if skip_first and params:
        params = params[1:]
    listed, words, has_section, section = _documented_names(doc)
    problems = []
    names = []
    for p in params:
        names.append(p.name)
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            if p.name in listed or p.name in words or re.search(r"\barguments?\b", doc):
                continue
        elif p.name in listed or p.name in words:
            continue
        problems.append(f"{label}: parameter {p.name!r} is not documented")
    if has_section:
        extra = section - set(names)
        if extra and not any(p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) for p in params):
            problems.append(f"{label}: Parameters lists {sorted(extra)}, not in the signature {sig}")
    return problems


def _defined_here(obj):
    mod = getattr(_unwrap(obj), "__module__", "") or ""
    return mod == PACKAGE or mod.startswith(PACKAGE + ".")


def _function_problems(func, label, skip_first=False):
    func = _unwrap(func)
    doc = inspect.getdoc(func)
    if not doc or not doc.strip():
        return [f"{label}: no docstring"]
    return _signature_problems(func, doc, label, skip_first)


def _class_problems(cls, label):
    problems = []
    doc = cls.__dict__.get("__doc__")
    if not doc or not doc.strip():
        return [f"{label}: no docstring"]
    init = cls.__dict__.get("__init__")
    if init is None and "__dataclass_fields__" in cls.__dict__:
        init = cls.__init__
    # (not an __init__ put there by typing.Protocol and the like)
    if inspect.isfunction(init) and init.__qualname__ == f"{cls.__qualname__}.__init__":
        init_doc = doc + "\n" + (init.__doc__ or "")
        problems += _signature_problems(init, init_doc, f"{label}()", skip_first=True)
    # a protocol's stub methods may be documented in the class's "Methods" section
    in_methods = {re.split(r"\W", entry, maxsplit=1)[0]
                  for entry in _section_names_raw(_sections(doc).get("Methods", ""))}
    for name, attr in cls.__dict__.items():
        if name.startswith("_"):
            continue
        where = f"{label}.{name}"
        if name in in_methods and not (getattr(attr, "__doc__", None) or "").strip():
            continue
        if isinstance(attr, property):
            if not (attr.__doc__ or "").strip():
                problems.append(f"{where}: property without a docstring")
        elif isinstance(attr, (classmethod, staticmethod)):
            problems += _function_problems(attr.__func__, where,
                                           skip_first=isinstance(attr, classmethod))
        elif inspect.isfunction(attr) or hasattr(attr, "py_func"):
            problems += _function_problems(attr, where, skip_first=True)
    return problems


def _module_problems(module):
    problems = []
    if not (module.__doc__ or "").strip():
        problems.append(f"{module.__name__}: no module docstring")
    if not hasattr(module, "__all__"):
        return problems + [f"{module.__name__}: no __all__"]
    for name in module.__all__:
        label = f"{module.__name__}.{name}"
        if not hasattr(module, name):
            problems.append(f"{label}: listed in __all__ but not defined")
            continue
        obj = getattr(module, name)
        if inspect.ismodule(obj) or not _defined_here(obj):
            continue
        home = getattr(_unwrap(obj), "__module__", None)
        if home != module.__name__:
            continue  # a re-export: checked where it is defined
        if inspect.isclass(obj):
            problems += _class_problems(obj, label)
        elif inspect.isfunction(_unwrap(obj)):
            problems += _function_problems(obj, label)
    return problems


@pytest.mark.parametrize("module_name", _public_modules())
def test_public_names_have_documented_signatures(module_name):
    module = _import(module_name)
    problems = _module_problems(module)
    assert not problems, "undocumented public API:\n  " + "\n  ".join(problems)


def test_reexports_resolve():
    """Every name of the top-level ``__all__`` resolves to a documented object."""
    for name in setmembership.__all__:
        obj = getattr(setmembership, name)
        if isinstance(obj, (str, int, float, tuple, dict)):
            continue
        assert (getattr(obj, "__doc__", None) or "").strip(), f"setmembership.{name} has no docstring"


# ---------------------------------------------------------------- the checker itself
def _undocumented(a, b):
    return a + b


def _documented(a, b):
    """Add.

    Parameters
    ----------
    a, b : float
        Terms.
    """
    return a + b


def _literal_only(n):
    """Scratch of length ``2 * n``."""
    return n


def _stale(a):
    """Stale.

    Parameters
    ----------
    a : float
    b : float
    """
    return a


class _Bad:
    """A class whose constructor argument is not documented."""

    def __init__(self, x):
        self.x = x

    def method(self, y):
        return y

    @property
    def prop(self):
        return 1


def test_checker_catches_what_it_should():
    assert _function_problems(_undocumented, "f") == ["f: no docstring"]
    assert _function_problems(_documented, "f") == []
    assert _function_problems(_literal_only, "f") == []
    assert any("not in the signature" in p for p in _function_problems(_stale, "f"))
    problems = _class_problems(_Bad, "Bad")
    assert any("'x' is not documented" in p for p in problems)
    assert any("Bad.method: no docstring" in p for p in problems)
    assert any("Bad.prop: property" in p for p in problems)
