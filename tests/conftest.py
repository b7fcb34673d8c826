"""Shared fixtures. ``client`` is a TestClient over ``create_app`` on a temporary data dir
(a real SQLite file); ``make_client(**settings)`` builds one with other settings."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import ExitStack
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app


@pytest.fixture
def data_dir(tmp_path: Path) -> Path:
    return tmp_path / "data"


@pytest.fixture
def make_client(data_dir: Path) -> Iterator[Callable[..., TestClient]]:
    """``make_client(plan_deadline_s=0.001, ...)``: a started TestClient (closed after the test)."""
    with ExitStack() as stack:

        def make(**overrides) -> TestClient:
            settings = Settings(**{"data_dir": data_dir, **overrides})
            return stack.enter_context(TestClient(create_app(settings)))

        yield make


@pytest.fixture
def client(make_client: Callable[..., TestClient]) -> TestClient:
    return make_client()
