"""The brain never touches the body: no module of mhmap/ except the CLI imports pybullet or sim."""
import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = ("pybullet", "sim")


def _imports(path: Path):
    """Static imports, and run-time loads by ``importlib.import_module("...")`` or
    ``__import__("...")`` with a literal name (a loop over literal names included)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module
        elif isinstance(node, ast.Call) and _is_loader(node.func) and node.args:
            arg = node.args[0]
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                yield node.lineno, arg.value
            elif isinstance(arg, ast.Name):
                # __import__(mod) inside `for mod in ("a", "b")`: every literal of the loop
                for loop in ast.walk(tree):
                    if isinstance(loop, ast.For) and isinstance(loop.target, ast.Name) and loop.target.id == arg.id \
                            and isinstance(loop.iter, (ast.Tuple, ast.List)):
                        for el in loop.iter.elts:
                            if isinstance(el, ast.Constant) and isinstance(el.value, str):
                                yield node.lineno, el.value


def _is_loader(f) -> bool:
    return (isinstance(f, ast.Name) and f.id in ("__import__", "import_module")) or \
        (isinstance(f, ast.Attribute) and f.attr == "import_module")


def test_the_scan_sees_run_time_loads(tmp_path):
    p = tmp_path / "m.py"
    p.write_text("import importlib\nimportlib.import_module('sim.x')\n__import__('pybullet')\n"
                 "for mod in ('numpy', 'pybullet'):\n    __import__(mod)\n")
    assert sorted(m for _, m in _imports(p)) == ["importlib", "numpy", "pybullet", "pybullet", "sim.x"]


def test_mhmap_does_not_import_body():
    bad = []
    for py in sorted((ROOT / "mhmap").rglob("*.py")):
        if py.relative_to(ROOT).as_posix() == "mhmap/cli.py":
            continue
        for line, mod in _imports(py):
            if mod.split(".")[0] in FORBIDDEN:
                bad.append(f"{py.relative_to(ROOT)}:{line} imports {mod}")
    assert not bad, "\n".join(bad)
    # and the scan itself sees imports (guards against a scan that finds nothing)
    assert any(m == "numpy" for _, m in _imports(ROOT / "mhmap" / "geometry" / "poses.py"))


def test_importing_every_brain_module_loads_no_pybullet():
    mods = [".".join(p.relative_to(ROOT).with_suffix("").parts) for p in sorted((ROOT / "mhmap").rglob("*.py"))
            if p.name != "cli.py" and "__pycache__" not in p.parts]
    mods = [m[:-len(".__init__")] if m.endswith(".__init__") else m for m in mods]
    code = ("import importlib, sys\n"
            f"for m in {mods!r}:\n    importlib.import_module(m)\n"
            "bad = [m for m in sys.modules if m == 'pybullet' or m == 'sim' or m.startswith('sim.')]\n"
            "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "", f"brain modules pulled in: {out.stdout.strip()}"


# ---------------------------------------------------------------- layers point one way

def _graph():
    from experiments.code_metrics import import_graph
    return import_graph(ROOT)


def test_no_import_cycles_between_packages():
    from experiments.code_metrics import package_cycles
    g = _graph()
    assert g.has_edge("mhmap.mappers", "mhmap.filter.mapper")          # the scan sees the registry's imports
    assert package_cycles(g) == []


def test_mapping_never_imports_the_filter():
    bad = [(a, b) for a, b in _graph().edges if a.startswith("mhmap.mapping") and b.startswith("mhmap.filter")]
    assert bad == []


def test_no_command_imports_another_command_or_the_cli():
    cmd = ("mhmap.commands.", "sim.commands.")
    g = _graph()
    commands = [m for m in g if m.startswith(cmd)]
    assert len(commands) >= 9
    bad = [(a, b) for a in commands for b in g.successors(a) if b.startswith(cmd) or b == "mhmap.cli"]
    assert bad == []


def test_every_project_error_derives_from_mhmap_error():
    """One base, caught once in mhmap/cli.py: every exception class defined in mhmap/ or sim/."""
    import importlib
    import inspect

    from mhmap.errors import MhmapError
    mods = [".".join(p.relative_to(ROOT).with_suffix("").parts) for pkg in ("mhmap", "sim")
            for p in sorted((ROOT / pkg).rglob("*.py")) if "__pycache__" not in p.parts]
    errors = []
    for m in mods:
        mod = importlib.import_module(m[:-len(".__init__")] if m.endswith(".__init__") else m)
        errors += [c for _, c in inspect.getmembers(mod, inspect.isclass)
                   if issubclass(c, BaseException) and c.__module__ == mod.__name__]
    assert len(errors) >= 15
    assert [c.__qualname__ for c in errors if not issubclass(c, MhmapError)] == []
