"""Code-shape figures for issue 16, measured with ``ast``: configuration fields per section,
functions over 60 lines, files over 400 lines, and import cycles between the project's modules
(``importlib.import_module("…")`` and ``__import__("…")`` with a literal name count as imports).

``python -m experiments.code_metrics [--repo DIR]`` prints a Markdown report.
"""
from __future__ import annotations

import argparse
import ast
import dataclasses
import importlib
import sys
from pathlib import Path

import networkx as nx

PACKAGES = ("mhmap", "sim", "experiments")
LONG_FUNCTION = 60
LONG_FILE = 400


def source_files(repo: Path) -> list[Path]:
    files = [p for pkg in PACKAGES for p in sorted((repo / pkg).rglob("*.py"))]
    return files + sorted((repo / "tests").glob("*.py"))


def module_name(repo: Path, path: Path) -> str:
    parts = list(path.relative_to(repo).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def long_functions(tree: ast.AST, limit: int = LONG_FUNCTION) -> list[tuple[str, int]]:
    """(name, lines) of every function or method whose body spans more than ``limit`` lines."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            n = node.end_lineno - node.lineno + 1
            if n > limit:
                found.append((node.name, n))
    return found


def imported_names(tree: ast.AST, module: str, is_package: bool) -> set[str]:
    """Absolute names of the modules a module imports, dynamic literal loads included."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = module.split(".") if is_package else module.split(".")[:-1]
                pkg = pkg[: len(pkg) - node.level + 1]
                base = ".".join(pkg + ([base] if base else []))
            names.add(base)
            names.update(f"{base}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            f = node.func
            fname = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if fname in ("import_module", "__import__") and isinstance(node.args[0].value, str):
                names.add(node.args[0].value)
    return names


def import_graph(repo: Path) -> nx.DiGraph:
    modules = {module_name(repo, p): p for p in source_files(repo) if not p.parts[-2] == "tests"}
    g = nx.DiGraph()
    g.add_nodes_from(modules)
    for mod, path in modules.items():
        tree = ast.parse(path.read_text())
        for name in imported_names(tree, mod, path.name == "__init__.py"):
            # the deepest project module the name refers to
            while name and name not in modules:
                name = name.rpartition(".")[0]
            if name and name != mod and not mod.startswith(name + "."):
                g.add_edge(mod, name)
    return g


def package_cycles(g: nx.DiGraph) -> list[list[str]]:
    """Cycles between subpackages (``mhmap.mapping`` → ``mhmap.filter`` → ``mhmap.mapping``)."""
    p = nx.DiGraph()
    for a, b in g.edges:
        pa, pb = ".".join(a.split(".")[:2]), ".".join(b.split(".")[:2])
        if pa != pb:
            p.add_edge(pa, pb)
    return [c for c in nx.simple_cycles(p)]


def config_sections(repo: Path) -> dict[str, int]:
    """Fields per section of the configuration tree (``MhmapConfig`` and what it nests)."""
    sys.path.insert(0, str(repo))
    try:
        config = importlib.import_module("mhmap.config")
    finally:
        sys.path.pop(0)
    counts: dict[str, int] = {}

    def walk(cls, prefix):
        fields = dataclasses.fields(cls)
        leaves = 0
        for f in fields:
            sub = f.default_factory if f.default_factory is not dataclasses.MISSING else None
            if isinstance(sub, type) and dataclasses.is_dataclass(sub):
                walk(sub, f"{prefix}.{f.name}" if prefix else f.name)
            else:
                leaves += 1
        if leaves:
            counts[prefix or "(top)"] = leaves
    walk(config.MhmapConfig, "")
    return counts


def report(repo: Path) -> str:
    lines = ["| figure | value |", "|---|---|"]
    long_f, long_files = [], []
    for p in source_files(repo):
        text = p.read_text()
        n = text.count("\n")
        rel = p.relative_to(repo)
        if n > LONG_FILE:
            long_files.append((str(rel), n))
        for name, k in long_functions(ast.parse(text)):
            long_f.append((f"{rel}:{name}", k))
    g = import_graph(repo)
    cycles = package_cycles(g)
    lines.append(f"| functions over {LONG_FUNCTION} lines | {len(long_f)} |")
    lines.append(f"| files over {LONG_FILE} lines | {len(long_files)} |")
    lines.append(f"| package import cycles | {len(cycles)} |")
    out = "\n".join(lines)
    out += "\n\nconfiguration sections (leaf fields):\n" + "\n".join(
        f"- {k}: {v}" for k, v in config_sections(repo).items())
    out += "\n\nlong functions:\n" + "\n".join(f"- {k} ({v})" for k, v in sorted(long_f))
    out += "\n\nlong files:\n" + "\n".join(f"- {k} ({v})" for k, v in sorted(long_files))
    out += "\n\ncycles:\n" + "\n".join(f"- {' → '.join(c)}" for c in cycles)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repo", type=Path, default=Path(__file__).resolve().parents[1])
    print(report(ap.parse_args(argv).repo.resolve()))


if __name__ == "__main__":
    main()
