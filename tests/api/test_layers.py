"""The layering of the README's "Layers", held by the code: who may import whom (the contracts in
pyproject.toml, run by import-linter), and routes that reach no further than the service."""

from __future__ import annotations

import ast
from pathlib import Path

from importlinter.cli import lint_imports

import app.api
from app.storage.models import Base

API = Path(app.api.__file__).parent
PYPROJECT = API.parent.parent / "pyproject.toml"
ORM_CLASSES = {mapper.class_.__name__ for mapper in Base.registry.mappers}


def api_nodes() -> list[tuple[Path, ast.AST]]:
    return [
        (path, node)
        for path in sorted(API.rglob("*.py"))
        for node in ast.walk(ast.parse(path.read_text(), str(path)))
    ]


def where(path: Path, node: ast.AST) -> str:
    return f"{path.relative_to(API.parent.parent)}:{node.lineno}"


def reaches(attribute: str) -> list[str]:
    """Where app/api reads `attribute` off anything (`rig.loop`, `rig.loop.clock`, …)."""
    return [
        where(path, node)
        for path, node in api_nodes()
        if isinstance(node, ast.Attribute) and node.attr == attribute
    ]


def called(name: str, node: ast.AST) -> bool:
    if not isinstance(node, ast.Call):
        return False
    func = node.func
    return (func.id if isinstance(func, ast.Name) else getattr(func, "attr", None)) == name


def test_every_import_contract_is_kept() -> None:
    """Its report (stdout) names each broken contract and the import chain that breaks it."""
    assert lint_imports(config_filename=str(PYPROJECT), no_cache=True, no_logo=True) == 0


def test_no_route_reaches_the_loop() -> None:
    """The loop is the service's: a route asks the service (estop, thresholds, frames)."""
    assert reaches("loop") == []


def test_no_route_builds_an_orm_row() -> None:
    """Rows are built where their columns are decided: app/service and app/storage."""
    assert {"Run", "PolicyRow", "ModelRow"} <= ORM_CLASSES  # the rule sees the tables
    built = [
        where(path, node)
        for path, node in api_nodes()
        for name in ORM_CLASSES
        if called(name, node)
    ]
    assert built == []


def test_no_route_handles_a_driver_exception() -> None:
    """The service maps a driver's fault to its own error (a lost driver at reset: 409)."""
    named = [
        where(path, node)
        for path, node in api_nodes()
        if (isinstance(node, ast.Name) and node.id == "DriverFault")
        or (isinstance(node, ast.alias) and node.name == "DriverFault")
    ]
    assert named == []
