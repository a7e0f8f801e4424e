"""Nothing in samara's source unpickles or evaluates code (an AST scan, not a string grep)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SOURCE_DIRS = ("shared", "services", "worker", "api", "cli", "alembic")
"""Every package that ships; tests may build pickles on purpose (the planted-job test)."""

FORBIDDEN_CALLS = {
    ("pickle", "load"),
    ("pickle", "loads"),
    ("pickle", "Unpickler"),
    ("marshal", "load"),
    ("marshal", "loads"),
    ("shelve", "open"),
    ("dill", "load"),
    ("dill", "loads"),
    ("joblib", "load"),
    ("yaml", "load"),
    ("yaml", "unsafe_load"),
    ("yaml", "full_load"),
    ("pd", "read_pickle"),
    ("pandas", "read_pickle"),
}
"""(module alias, function) pairs that run code from data."""

FORBIDDEN_NAMES = {"eval", "exec", "compile", "__import__"}


def _sources() -> list[Path]:
    return sorted(p for d in SOURCE_DIRS for p in (REPO / d).rglob("*.py"))


def _keyword(call: ast.Call, name: str) -> ast.expr | None:
    return next((k.value for k in call.keywords if k.arg == name), None)


def _is_true(node: ast.expr | None) -> bool:
    return isinstance(node, ast.Constant) and node.value is True


def violations(tree: ast.AST) -> list[str]:
    """What in ``tree`` could unpickle or evaluate data, as ``line: what`` strings."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module in ("pickle", "dill", "marshal"):
            names = {a.name for a in node.names}
            if names & {"load", "loads", "Unpickler"}:
                out.append(f"{node.lineno}: from {node.module} import {sorted(names)}")
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        if isinstance(func, ast.Name) and func.id in FORBIDDEN_NAMES:
            out.append(f"{node.lineno}: {func.id}()")
        if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name):
            pair = (func.value.id, func.attr)
            if pair in FORBIDDEN_CALLS:
                out.append(f"{node.lineno}: {pair[0]}.{pair[1]}()")
            if pair == ("torch", "load") and not _is_true(_keyword(node, "weights_only")):
                out.append(f"{node.lineno}: torch.load without weights_only=True")
            if func.attr == "load" and _is_true(_keyword(node, "allow_pickle")):
                out.append(f"{node.lineno}: {pair[0]}.load(allow_pickle=True)")
        if (
            isinstance(func, ast.Name)
            and func.id in ("Queue", "Worker", "SimpleWorker")
            and _keyword(node, "serializer") is None
        ):
            out.append(f"{node.lineno}: RQ {func.id} without the JSON serializer")
    return out


@pytest.mark.reliability_smoke
def test_no_source_file_unpickles_or_evaluates() -> None:
    found = {
        str(path.relative_to(REPO)): v
        for path in _sources()
        if (v := violations(ast.parse(path.read_text(encoding="utf-8"), str(path))))
    }
    assert found == {}


@pytest.mark.reliability_smoke
def test_the_scan_catches_what_it_looks_for() -> None:
    planted = (
        "import pickle, torch, numpy as np\n"
        "pickle.loads(b'')\n"
        "torch.load('w.pt')\n"
        "torch.load('w.pt', weights_only=False)\n"
        "np.load('a.npy', allow_pickle=True)\n"
        "eval('1')\n"
        "Queue('q', connection=None)\n"
    )
    assert len(violations(ast.parse(planted))) == 6
    assert violations(ast.parse("torch.load('w.pt', weights_only=True)")) == []
