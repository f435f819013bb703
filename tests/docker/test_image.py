"""The image and compose file refuse to serve the rig without an operator token.

No Docker engine here: the entrypoint script runs as the image runs it, and the compose file
and Dockerfile are read for what makes them use it.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import yaml

DOCKER = Path(__file__).parents[2] / "docker"
ENTRYPOINT = DOCKER / "entrypoint.sh"
SETTINGS_LOAD = [sys.executable, "-c", "from app.config import Settings; print(Settings().token)"]


def run_entrypoint(env: dict[str, str], command: list[str]) -> subprocess.CompletedProcess:
    base = {k: v for k, v in os.environ.items() if not k.startswith("GYRE_")}
    return subprocess.run(
        ["sh", str(ENTRYPOINT), *command], env=base | env, capture_output=True, text=True
    )


def test_without_a_token_the_entrypoint_refuses_and_says_where_to_set_it() -> None:
    for env in ({}, {"GYRE_TOKEN": ""}, {"GYRE_TOKEN": "  "}):
        result = run_entrypoint(env, ["echo", "served"])
        assert result.returncode == 64 and result.stdout == ""
        assert "GYRE_TOKEN is not set; refusing to start" in result.stderr
        assert "docker/.env" in result.stderr


def test_with_a_token_it_runs_the_command_and_the_server_settings_load() -> None:
    result = run_entrypoint({"GYRE_TOKEN": "s3cret", "GYRE_VIEWER_TOKEN": ""}, SETTINGS_LOAD)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "**********"  # the token, as a secret that never prints


def test_the_image_runs_serve_through_the_entrypoint() -> None:
    lines = (DOCKER / "Dockerfile").read_text().splitlines()
    assert "COPY docker/entrypoint.sh /usr/local/bin/gyre-entrypoint" in lines
    assert lines.index('ENTRYPOINT ["gyre-entrypoint"]') < lines.index(
        'CMD ["gyre", "serve", "--host", "0.0.0.0"]'
    )
    assert os.access(ENTRYPOINT, os.X_OK)


def test_compose_requires_the_token_from_env() -> None:
    service = yaml.safe_load((DOCKER / "compose.yaml").read_text())["services"]["gyre"]
    assert service["environment"]["GYRE_TOKEN"] == "${GYRE_TOKEN:?set GYRE_TOKEN in docker/.env}"
    example = (DOCKER / ".env.example").read_text()
    assert "GYRE_TOKEN=\n" in example


def test_the_image_records_the_version_and_commit_its_build_is_given() -> None:
    """The build context has no .git: the version and commit come as build arguments, which
    compose passes on and `make image` takes from git, for setuptools-scm to record."""
    dockerfile = (DOCKER / "Dockerfile").read_text()
    for argument in ("ARG GYRE_VERSION=", "ARG GYRE_COMMIT="):
        assert argument in dockerfile.splitlines()
    assert 'SETUPTOOLS_SCM_PRETEND_VERSION_FOR_GYRE="$GYRE_VERSION"' in dockerfile
    assert 'SETUPTOOLS_SCM_PRETEND_METADATA_FOR_GYRE="{node=\\"g$GYRE_COMMIT\\"}"' in dockerfile
    build = yaml.safe_load((DOCKER / "compose.yaml").read_text())["services"]["gyre"]["build"]
    assert build["args"] == {"GYRE_VERSION": "${GYRE_VERSION:-}", "GYRE_COMMIT": "${GYRE_COMMIT:-}"}
    makefile = (DOCKER.parent / "Makefile").read_text()
    assert 'GYRE_COMMIT="$$(git rev-parse HEAD)" docker compose' in makefile


def test_the_image_keeps_its_data_in_the_volume_and_its_ui_in_the_package() -> None:
    lines = (DOCKER / "Dockerfile").read_text().splitlines()
    assert "ENV GYRE_DATA_DIR=/srv/gyre/data" in lines and "VOLUME /srv/gyre/data" in lines
    assert not any("GYRE_FRONTEND_DIR" in line for line in lines)
    assert "COPY --from=frontend /frontend/dist ./frontend/dist" in lines  # setup.py ships it
