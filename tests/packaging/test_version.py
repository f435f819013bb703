"""Provenance outside a checkout: the version and commit recorded when the package was built."""

from __future__ import annotations

import sys
import tomllib
import types
from pathlib import Path

import pytest

from app.storage import provenance

REPO = Path(__file__).resolve().parents[2]
COMMIT = "0123456789abcdef0123456789abcdef01234567"


def built_record(version: str, node: str | None, dirty: bool) -> types.ModuleType:
    """app/_version.py as setuptools-scm writes it from pyproject.toml's template."""
    template = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools_scm"]
    text = template["version_file_template"].format(
        version=version, scm_version=types.SimpleNamespace(node=node, dirty=dirty)
    )
    module = types.ModuleType("app._version")
    exec(compile(text, "app/_version.py", "exec"), module.__dict__)
    return module


@pytest.fixture
def no_checkout(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    """The code as installed: no .git beside the package."""
    monkeypatch.setattr(provenance, "PACKAGE_DIR", tmp_path)
    provenance.code_version.cache_clear()
    yield
    provenance.code_version.cache_clear()


def test_without_git_provenance_names_the_built_commit(no_checkout, monkeypatch) -> None:
    record = built_record("0.1.dev161+g0123456", "g" + COMMIT, dirty=False)
    monkeypatch.setitem(sys.modules, "app._version", record)
    version = provenance.code_version()
    assert version["commit"] == COMMIT and version["dirty"] is False
    assert version["version"] is not None


def test_a_build_without_git_records_no_commit(no_checkout, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "app._version", built_record("0.0", None, dirty=False))
    assert provenance.built_version() == {"version": "0.0", "commit": None, "dirty": None}
    assert provenance.code_version()["commit"] is None


def test_in_a_checkout_git_names_the_commit() -> None:
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    provenance.code_version.cache_clear()
    assert len(provenance.code_version()["commit"]) == 40
