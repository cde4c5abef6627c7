"""The type stubs (python/afckf.pyi, installed as afckf/__init__.pyi beside the module) against
the module itself: the same public names, and for every function and method the same
parameters (names, order, kind, defaults) as the signature pybind11 writes at the top of its
docstring, so a binding changed without its stub fails here."""

import ast
import inspect
import pathlib

import pytest

import afckf
from conftest import SOURCE_DIR

SOURCE_STUB = SOURCE_DIR / "python" / "afckf.pyi"
PACKAGE = pathlib.Path(afckf.__file__).parent


def stub_tree():
    return ast.parse(SOURCE_STUB.read_text())


def public(names):
    return {n for n in names if not n.startswith("_")}


def defined_names(body):
    """{name: [nodes]} of the functions, classes and annotated names a stub body defines."""
    out = {}
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out.setdefault(node.name, []).append(node)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out.setdefault(node.target.id, []).append(node)
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                out.setdefault(target.id, []).append(node)
    return out


def parameters(args):
    """[(name, kind, default or inspect.Parameter.empty)] of an ast.arguments."""
    positional = args.posonlyargs + args.args
    defaults = [inspect.Parameter.empty] * (len(positional) - len(args.defaults)) + \
        [ast.literal_eval(d) for d in args.defaults]
    out = [(a.arg, "positional", d) for a, d in zip(positional, defaults)]
    if args.vararg:
        out.append((args.vararg.arg, "*args", inspect.Parameter.empty))
    out += [(a.arg, "keyword-only", inspect.Parameter.empty if d is None else ast.literal_eval(d))
            for a, d in zip(args.kwonlyargs, args.kw_defaults)]
    if args.kwarg:  # its name is no part of the interface (pybind11 writes kwargs for any)
        out.append(("", "**kwargs", inspect.Parameter.empty))
    return out


def runtime_parameters(obj):
    """parameters() of the signature pybind11 puts on the first line of obj's docstring,
    "name(a: T, b: T = default, *, c: T = default, **kwargs) -> R", parsed as a def."""
    first = obj.__doc__.splitlines()[0]
    assert "(" in first and "->" in first, f"no pybind11 signature in {first!r}"
    (fn,) = ast.parse(f"def {first}: ...").body
    return parameters(fn.args)


def test_the_stub_is_installed_beside_the_module_with_py_typed():
    assert PACKAGE.name == "afckf" and pathlib.Path(afckf.__file__).name.startswith("__init__.")
    assert (PACKAGE / "py.typed").is_file()
    assert (PACKAGE / "__init__.pyi").read_text() == SOURCE_STUB.read_text(), "the build's copy is stale: rebuild"


def test_the_stub_has_the_module_public_names():
    names = defined_names(stub_tree().body)
    assert public(names) == public(dir(afckf))
    for dunder in ("__version__", "__commit__"):
        assert dunder in names and isinstance(getattr(afckf, dunder), str), dunder


def test_stub_functions_have_the_module_signatures():
    names = defined_names(stub_tree().body)
    functions = [n for n in public(dir(afckf)) if callable(getattr(afckf, n)) and not inspect.isclass(getattr(afckf, n))]
    assert functions, "the module has functions"
    for name in functions:
        (node,) = names[name]
        assert isinstance(node, ast.FunctionDef), name
        assert parameters(node.args) == runtime_parameters(getattr(afckf, name)), name


@pytest.mark.parametrize("cls", ["Filter"])
def test_stub_methods_and_properties_match_the_class(cls):
    (node,) = defined_names(stub_tree().body)[cls]
    runtime = getattr(afckf, cls)
    members = defined_names(node.body)
    assert public(members) == public(dir(runtime)), cls
    for name in public(members) | {"__init__"}:
        attr = inspect.getattr_static(runtime, name)
        nodes = members[name]
        is_property = [any(isinstance(d, ast.Name) and d.id == "property" for d in n.decorator_list) for n in nodes]
        assert all(is_property) == isinstance(attr, property), f"{cls}.{name}: property in one, not the other"
        if isinstance(attr, property):
            continue
        expected = runtime_parameters(attr)
        expected[0] = ("self", "positional", inspect.Parameter.empty)  # pybind11 writes self: afckf.Filter
        for n in nodes:
            got = parameters(n.args)
            # An @overload may narrow a parameter by leaving its default out (diagnostics:
            # Literal[True]); names, order and kinds are the same in each.
            assert [p[:2] for p in got] == [p[:2] for p in expected], f"{cls}.{name}"
            assert all(g[2] in (e[2], inspect.Parameter.empty) for g, e in zip(got, expected)), f"{cls}.{name}"
        assert any(parameters(n.args) == expected for n in nodes), f"{cls}.{name}: no overload has every default"


def test_stub_exception_classes_have_the_module_bases():
    names = defined_names(stub_tree().body)
    for name in ("Error", "InputError"):
        (node,) = names[name]
        bases = [b.id for b in node.bases]
        assert [c.__name__ for c in getattr(afckf, name).__bases__] == bases, name


def typed_dict_keys(name):
    """The keys of the stub's TypedDict class NAME, in order."""
    (node,) = defined_names(stub_tree().body)[name]
    return [n.target.id for n in node.body if isinstance(n, ast.AnnAssign)]


def test_the_stub_dicts_of_metrics_errors_and_metric_fields_have_the_module_keys():
    q = [[1.0, 0.0, 0.0, 0.0]] * 3
    assert typed_dict_keys("_Metrics") == list(afckf.metrics(q, q))
    assert typed_dict_keys("_Errors") == list(afckf.errors(q, q))
    assert all(typed_dict_keys("_MetricField") == list(f) for f in afckf.metric_fields())
    assert typed_dict_keys("_DiagnosticSignal") == list(afckf.Filter("afckf").diagnostic_signals[0])
