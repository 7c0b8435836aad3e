"""The typed stub (asad/_asad.pyi) says what the compiled module has: every
class, function, method and property, with the same parameters and
defaults, so that code type-checked against it runs."""

import ast
import inspect
import pathlib

import asad
import asad._asad as native

STUB = pathlib.Path(asad.__file__).with_name("_asad.pyi")


def stub_tree():
    return ast.parse(STUB.read_text())


def stub_parameters(fn: ast.FunctionDef):
    """(name, kind, default source or None) of a stub function's parameters."""
    a = fn.args
    out = []
    positional = a.posonlyargs + a.args
    defaults = [None] * (len(positional) - len(a.defaults)) + list(a.defaults)
    for arg, d in zip(positional, defaults):
        out.append((arg.arg, "positional", None if d is None else ast.literal_eval(d)))
    for arg, d in zip(a.kwonlyargs, a.kw_defaults):
        out.append((arg.arg, "keyword", None if d is None else ast.literal_eval(d)))
    return [p for p in out if p[0] != "self"]


def runtime_parameters(obj):
    """The same, from the compiled object's text signature; `...` where its
    default is not a literal (a Rust constant)."""
    out = []
    for p in inspect.signature(obj).parameters.values():
        if p.name == "self":
            continue
        kind = "keyword" if p.kind is inspect.Parameter.KEYWORD_ONLY else "positional"
        default = None if p.default is inspect.Parameter.empty else p.default
        out.append((p.name, kind, default))
    return out


# The defaults that the compiled module takes from Rust constants (its text
# signature shows them as `...`), by parameter name: the stub must write
# the constant's value.
RUST_DEFAULTS = {"seed": asad.DEFAULT_SEED, "steps": asad.DEFAULT_STEPS}


def same_parameters(stub, runtime, where):
    assert [(n, k) for n, k, _ in stub] == [(n, k) for n, k, _ in runtime], where
    for (name, _, want), (_, _, got) in zip(stub, runtime):
        if got is Ellipsis:
            assert name in RUST_DEFAULTS, f"{where}: {name} defaults to a Rust constant that RUST_DEFAULTS does not name"
            got = RUST_DEFAULTS[name]
        if got is not None:
            assert want == got, f"{where}: {name} defaults to {got!r}, the stub says {want!r}"


def test_every_class_and_function_of_the_stub_is_there_with_its_parameters():
    checked = 0
    for node in stub_tree().body:
        if isinstance(node, ast.FunctionDef):
            obj = getattr(native, node.name)
            same_parameters(stub_parameters(node), runtime_parameters(obj), node.name)
            checked += 1
        elif isinstance(node, ast.ClassDef):
            cls = getattr(native, node.name)
            stub_names = set()
            for item in node.body:
                if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                    assert hasattr(cls, item.target.id), f"{node.name}.{item.target.id} is in the stub, not in the module"
                    stub_names.add(item.target.id)
                if not isinstance(item, ast.FunctionDef):
                    continue
                stub_names.add(item.name)
                where = f"{node.name}.{item.name}"
                assert hasattr(cls, item.name), f"{where} is in the stub, not in the module"
                member = getattr(cls, item.name)
                is_property = any(isinstance(d, ast.Name) and d.id == "property" for d in item.decorator_list)
                if item.name == "__init__":
                    same_parameters(stub_parameters(item), runtime_parameters(cls), where)
                elif not is_property and not item.name.startswith("__") and getattr(member, "__text_signature__", None):
                    # (Slots such as __contains__ have Python's own parameter names.)
                    same_parameters(stub_parameters(item), runtime_parameters(member), where)
                checked += 1
            public = {n for n in vars(cls) if not n.startswith("_")}
            missing = public - stub_names
            assert not missing, f"{node.name}: {sorted(missing)} are in the module, not in the stub"
    assert checked > 40


def test_the_stub_names_every_public_function_and_class():
    stub = {n.name for n in stub_tree().body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    stub |= {
        t.id
        for n in stub_tree().body
        if isinstance(n, (ast.Assign, ast.AnnAssign))
        for t in (n.targets if isinstance(n, ast.Assign) else [n.target])
        if isinstance(t, ast.Name)
    }
    public = {n for n in dir(native) if not n.startswith("_")}
    assert public <= stub, f"{sorted(public - stub)} are in the module, not in the stub"
