"""Layers import only downward (docs/design.md §1): read from the source, so no lazy import hides a cycle."""

from __future__ import annotations

import ast
from pathlib import Path

import etsim

#: Bottom to top; a module may import its own layer or any layer before it.
LAYERS = [
    {
        "errors",
        "config",
        "files",
        "segments",
        "geometry",
        "resources",
        "allocator",
        "kernel_isa",
        "process",
        "threads",
        "tasks",
    },
    {"scene"},
    {"sim"},
    {"render"},
    {"events"},
    {"tracks"},
    {"data"},
    {"models"},
    {"train"},
    {"eval"},
    {"vo"},
    {"envs"},
    {"viz"},
    {"cli"},
]


def _layer(module: str) -> int:
    top = module.split(".")[1] if "." in module else ""
    for i, names in enumerate(LAYERS):
        if top in names:
            return i
    raise AssertionError(f"module etsim.{top} is in no layer of this test: add it to LAYERS")


def test_imports_only_go_down():
    root = Path(etsim.__file__).parent
    bad = []
    for path in root.rglob("*.py"):
        rel = path.relative_to(root.parent).with_suffix("")
        module = ".".join(rel.parts).removesuffix(".__init__")
        if module == "etsim":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            targets = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else ([node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            )
            for target in targets:
                if target.startswith("etsim.") and _layer(target) > _layer(module):
                    bad.append(f"{module} imports {target}")
    assert not bad, bad
