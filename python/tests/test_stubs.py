"""The type stubs describe the package as it is: every public name and Machine method."""

import ast
import pathlib

import trislide

STUBS = pathlib.Path(trislide.__file__).with_name("__init__.pyi")


def stub_tree():
    return ast.parse(STUBS.read_text())


def test_the_stubs_and_py_typed_ship_with_the_package():
    assert STUBS.exists()
    assert STUBS.with_name("py.typed").exists()


def test_every_public_name_has_a_stub():
    tree = stub_tree()
    names = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    names |= {t.id for n in tree.body if isinstance(n, ast.AnnAssign) for t in [n.target] if isinstance(t, ast.Name)}
    assert set(trislide.__all__) <= names, set(trislide.__all__) - names


def test_every_machine_method_has_a_stub_with_its_parameters():
    tree = stub_tree()
    machine = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Machine")
    stubbed = {f.name: [a.arg for a in f.args.args] for f in machine.body if isinstance(f, ast.FunctionDef)}
    public = [k for k in dir(trislide.Machine) if not k.startswith("_")]
    assert set(public) <= set(stubbed), set(public) - set(stubbed)
    import inspect

    for name, params in stubbed.items():
        member = inspect.getattr_static(trislide.Machine, name, None)
        if isinstance(member, (staticmethod, classmethod)):
            real = list(inspect.signature(member.__func__).parameters)
        elif callable(member) and not name.startswith("__"):
            real = list(inspect.signature(member).parameters)
        else:
            continue
        assert params == real, (name, params, real)
