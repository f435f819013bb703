"""Fixtures: the app with its lifespan on a fresh SQLite file and a fast simulated rig."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app
from app.service.rig_service import RigService
from tests.api.utils import TEST_ACCESS, operator_client

FAST_SIM_SPEED = 200.0


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return Settings(
        db_url=f"sqlite:///{tmp_path / 'gyre.db'}",
        sim_speed=FAST_SIM_SPEED,
        fit_warm_up=False,  # most tests never fit; tests/service/test_fit_worker.py warms it
        frontend_dir=tmp_path / "no-frontend",
        **TEST_ACCESS,
    )


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    """The app, signed in as the operator (the token on every request)."""
    with operator_client(create_app(settings)) as client:
        yield client


@pytest.fixture
def rig(client: TestClient) -> RigService:
    return client.app.state.rig
