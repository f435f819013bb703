"""The layering of the README's "Layers", held by the code: who may import whom (the contracts in
pyproject.toml, run by import-linter), and routes that reach no further than the service."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest
from grimp import ImportGraph
from importlinter.adapters.building import GraphBuilder
from importlinter.application.app_config import settings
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


def lint() -> int:
    """import-linter on pyproject.toml's contracts: 0 when every one is kept; its report
    (stdout) names each broken contract and the import chain that breaks it."""
    return lint_imports(config_filename=str(PYPROJECT), no_cache=True, no_logo=True)


class PlantedImport(GraphBuilder):
    """The code's import graph, with one import more: as if `importer` imported `imported`."""

    def __init__(self, importer: str, imported: str) -> None:
        self.importer, self.imported = importer, imported

    def build(self, *args, **kwargs) -> ImportGraph:
        graph = super().build(*args, **kwargs)
        graph.add_import(
            importer=self.importer,
            imported=self.imported,
            line_number=1,
            line_contents=f"import {self.imported}",
        )
        return graph


@pytest.fixture
def plant() -> Iterator:
    """Plant an import into the graph the contracts are checked on (import-linter's own seam
    for its builder), for one test."""
    builder = settings.GRAPH_BUILDER
    yield lambda importer, imported: settings.configure(
        GRAPH_BUILDER=PlantedImport(importer, imported)
    )
    settings.configure(GRAPH_BUILDER=builder)


def test_every_import_contract_is_kept() -> None:
    assert lint() == 0


@pytest.mark.parametrize(
    ("importer", "imported"),
    [
        ("app.api.routes.runs", "app.storage.models"),  # a route building or reading rows
        ("app.api.routes.rigs", "app.storage.lease"),
        ("app.api.routes.rig", "app.control.loop"),  # a route reaching the loop
        ("app.api.routes.models", "sqlalchemy"),  # a route with a query of its own
        ("app.api.schemas", "sqlalchemy"),  # a session anywhere in app/api but its deps
        ("app.service.fits", "starlette"),  # the service on the web framework's threads
        ("app.storage.recorder", "fastapi"),
    ],
)
def test_a_forbidden_import_breaks_a_contract(plant, importer: str, imported: str) -> None:
    """The contracts do hold these: each import, were it made, fails the lint."""
    plant(importer, imported)
    assert lint() == 1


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
