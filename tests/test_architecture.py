"""The layering of docs/architecture.md, read off the source with ``ast`` (nothing is imported):
no import cycle between modules, bpy only in the Blender backend and the add-on, training depends on
datagen one way."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("datagen", "training", "blender_addons")
BPY_ALLOWED = ("datagen/blender/", "blender_addons/")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _sources() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _imports(path: Path, module: str, is_package: bool, modules: set[str] | None = None) -> set[str]:
    """Absolute names of every module ``path`` imports, at any depth (lazy imports count too:
    a function-level import is still a dependency). ``from pkg import sub`` of a submodule
    ``sub`` (one of ``modules``) names ``pkg.sub`` only, not ``pkg`` itself."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = module.split(".") if is_package else module.split(".")[:-1]
    modules = modules or set()
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                stem = here[:len(here) - node.level + 1]
                base = ".".join(stem + ([base] if base else []))
            names = {f"{base}.{alias.name}" for alias in node.names}
            out.update(names)
            if not names <= modules:
                out.add(base)
    return out


def _graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports (an import of a package names its __init__)."""
    sources = _sources()
    graph = {}
    for module, path in sources.items():
        names = _imports(path, module, path.name == "__init__.py", set(sources))
        deps = {name for name in names if name in sources}
        deps.discard(module)
        graph[module] = deps
    return graph


def _strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module: the import cycles."""
    names = sorted(graph)
    at = {name: k for k, name in enumerate(names)}
    edges = [(at[a], at[b]) for a in names for b in graph[a]]
    rows, cols = zip(*edges) if edges else ((), ())
    matrix = csr_matrix((np.ones(len(edges)), (rows, cols)), shape=(len(names), len(names)))
    _, labels = connected_components(matrix, directed=True, connection="strong")
    groups: dict[int, list[str]] = {}
    for name, label in zip(names, labels):
        groups.setdefault(int(label), []).append(name)
    return sorted(g for g in groups.values() if len(g) > 1)


def test_cycle_finder_finds_a_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _strongly_connected(graph) == [["a", "b", "c"]]
    assert _strongly_connected({"a": {"b"}, "b": set()}) == []


def test_relative_imports_resolve(tmp_path):
    src = tmp_path / "m.py"
    src.write_text("from . import codecs\nfrom ..seeds import Seeds\n")
    found = _imports(src, "datagen.dataset.m", False, {"datagen.dataset.codecs", "datagen.seeds"})
    assert found == {"datagen.dataset.codecs", "datagen.seeds.Seeds", "datagen.seeds"}


@pytest.mark.parametrize("package", ["datagen", "training"])
def test_no_import_cycle(package):
    graph = _graph()
    cycles = [c for c in _strongly_connected(graph) if any(m.split(".")[0] == package for m in c)]
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_bpy_only_in_the_blender_backend_and_the_addon():
    offenders = []
    for module, path in _sources().items():
        rel = path.relative_to(ROOT).as_posix()
        if rel.startswith(BPY_ALLOWED):
            continue
        names = _imports(path, module, path.name == "__init__.py")
        if any(n == "bpy" or n.startswith(("bpy.", "bmesh", "mathutils")) for n in names):
            offenders.append(rel)
    assert not offenders, f"bpy imported outside {BPY_ALLOWED}: {offenders}"


def test_datagen_does_not_import_training():
    offenders = sorted(m for m, deps in _graph().items()
                       if m.startswith("datagen") and any(d.startswith("training") for d in deps))
    assert not offenders, f"datagen must not depend on training: {offenders}"


# Folder -> the project modules it may import besides its own (docs/architecture.md's table).
ALLOWED = {
    "datagen.rooms": ("datagen.seeds", "datagen.spec", "datagen.geometry"),
    "datagen.people": ("datagen.seeds", "datagen.spec", "datagen.humans", "datagen.geometry"),
    "datagen.blender": ("datagen.spec", "datagen.dataset", "datagen.recipe", "datagen.render_presets"),
    "datagen.dataset": ("datagen.atomic", "datagen.spec", "datagen.geometry"),
    "datagen.export": ("datagen.scene", "datagen.spec", "datagen.dataset", "datagen.seeds", "datagen.atomic"),
    "training": ("datagen.atomic", "datagen.schema", "datagen.dataset", "datagen.humans"),
}


def _within(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


@pytest.mark.parametrize("folder", sorted(ALLOWED))
def test_folders_import_only_what_the_architecture_allows(folder):
    graph = _graph()
    offenders = sorted(f"{m} -> {d}" for m, deps in graph.items() if _within(m, folder)
                       for d in deps
                       if not _within(d, folder) and not any(_within(d, a) for a in ALLOWED[folder]))
    assert not offenders, offenders


def test_only_the_cli_drives_the_pipeline():
    offenders = sorted(m for m, deps in _graph().items()
                       if not (_within(m, "datagen.pipeline") or m == "datagen.cli")
                       and any(_within(d, "datagen.pipeline") for d in deps))
    assert not offenders, offenders
