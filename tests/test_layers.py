"""The package's layers read bottom-up: no module imports one above it (CONTRIBUTING.md)."""

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1] / "src" / "radarloc"

#: Top-level modules and subpackages by layer; imports may only go to a lower layer.
LAYERS = [
    {"errors", "constants", "__init__"},
    {"limits", "_validation", "_accel"},
    {"_signal", "waveform", "_linalg_kernel"},
    # a leaf below every result whose .plot() delegates to it (matplotlib imported lazily)
    {"plotting"},
    {"results"},
    {"data", "geometry"},
    {"spectral", "analysis", "simulation"},
    {"multipath", "association", "array"},
    {"fmcw"},
    {"pipeline"},
    {"scenario", "demo", "sweep", "reproduce"},
    {"io", "_selftest"},
    {"cli"},
    {"__main__"},
]
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def _imports(path: pathlib.Path) -> set[str]:
    """Top-level radarloc names a module imports (module level and inside functions)."""
    pkg = list(path.relative_to(ROOT).parent.parts)
    out = set()
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level == 0:
            if node.module and node.module.startswith("radarloc."):
                out.add(node.module.split(".")[1])
            continue
        base = pkg[: len(pkg) - (node.level - 1)]
        parts = base + (node.module.split(".") if node.module else [])
        if parts:
            out.add(parts[0].removesuffix(".py"))
        else:  # from . import x (at the top level)
            out |= {a.name for a in node.names}
    return out


def test_every_module_is_in_a_layer():
    names = {p.relative_to(ROOT).parts[0].removesuffix(".py") for p in ROOT.glob("*")
             if p.suffix == ".py" or (p.is_dir() and (p / "__init__.py").exists())}
    assert names <= set(RANK), sorted(names - set(RANK))


def test_imports_only_go_down():
    bad = []
    for path in ROOT.rglob("*.py"):
        src = path.relative_to(ROOT).parts[0].removesuffix(".py")
        for tgt in _imports(path):
            if tgt == src or tgt not in RANK or tgt == "__version__":
                continue
            if RANK[tgt] >= RANK[src] and not (src, tgt) == ("__init__", "errors"):
                bad.append(f"{path.relative_to(ROOT)} imports {tgt}")
    assert not bad, bad


def test_plot_delegates_only_delegate():
    # a result's .plot() imports radarloc.plotting when a figure is drawn (matplotlib is
    # imported there) and only delegates: its docstring, the import, one return
    bad = []
    for path in ROOT.rglob("*.py"):
        if RANK.get(path.relative_to(ROOT).parts[0].removesuffix(".py"), 99) > RANK["pipeline"]:
            continue  # above the numerical core: figures of their own
        methods = [f for c in ast.walk(ast.parse(path.read_text())) if isinstance(c, ast.ClassDef)
                   for f in c.body if isinstance(f, ast.FunctionDef)]
        for fn in methods:
            if fn.name != "plot":
                continue
            body = [n for n in fn.body
                    if not (isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant))]
            if (len(body) != 2 or not isinstance(body[0], ast.ImportFrom)
                    or (body[0].module or "").split(".")[-1] != "plotting"
                    or not isinstance(body[1], ast.Return)):
                bad.append(f"{path.relative_to(ROOT)}:{fn.lineno} {fn.name}")
    assert not bad, bad


def _module_imports() -> dict[str, set[str]]:
    """Every module's radarloc imports, module level and inside functions, by module name.

    ``from . import x`` names the submodule ``x`` where it is one; anything else names the
    module it comes from (a package: its ``__init__``).
    """
    graph = {}
    for path in ROOT.rglob("*.py"):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        pkg = parts[:-1]  # the package a relative import starts from
        name = ".".join(pkg if parts[-1] == "__init__" else parts)
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level:
                base = pkg[: len(pkg) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("radarloc"):
                continue
            for a in node.names:
                sub = pathlib.Path(ROOT.parent, *f"{target}.{a.name}".split("."))
                is_mod = sub.with_suffix(".py").exists() or (sub / "__init__.py").exists()
                edges.add(f"{target}.{a.name}" if is_mod else target)
        graph[name] = edges - {name}
    return graph


def test_no_module_imports_one_that_imports_it_back():
    # (a package's __init__ importing its submodules is the one direction allowed: a
    # submodule does not import from its own package's __init__)
    graph = _module_imports()
    state, loops = {}, []

    def visit(v, stack):
        state[v] = 1
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if state.get(w) == 1:
                loops.append(stack[stack.index(w):] + [w])
            elif w not in state:
                visit(w, stack)
        stack.pop()
        state[v] = 2

    for v in sorted(graph):
        if v not in state:
            visit(v, [])
    assert not loops, loops


def test_files_and_functions_stay_small():
    # (CONTRIBUTING.md: a file over 600 lines or a function over 120 lines of body is split
    # by role)
    big, long_ = [], []
    for path in ROOT.rglob("*.py"):
        text = path.read_text()
        if text.count("\n") > 600:
            big.append(str(path.relative_to(ROOT)))
        for fn in ast.walk(ast.parse(text)):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            body = fn.body
            doc = isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
            first = body[1] if doc and len(body) > 1 else body[0]
            if fn.end_lineno - first.lineno + 1 > 120:
                long_.append(f"{path.relative_to(ROOT)}:{fn.name}")
    assert not big and not long_, (big, long_)
