"""Shared fixtures. ``client`` is a TestClient over ``create_app`` on a temporary data dir
(a real SQLite file); ``make_client(**settings)`` builds one with other settings."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from hypothesis import settings as hypothesis_settings

from app.config import Settings
from app.main import create_app

# Property tests run a fixed set of examples by default, so that a run (and CI) is repeatable;
# HYPOTHESIS_PROFILE=explore (``make fuzz``) draws new random examples and keeps failures.
hypothesis_settings.register_profile("repeatable", derandomize=True, database=None)
hypothesis_settings.register_profile("explore", derandomize=False)
hypothesis_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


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


# -- PostgreSQL (scripts/ensure_postgres.sh; the tests fail, not skip, without it) -------------
import secrets  # noqa: E402
import subprocess  # noqa: E402

_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def postgres_url() -> str:
    """The test server's URL: ``CAMTRACK_TEST_POSTGRES_URL`` (set by ``make test``), else
    whatever ``scripts/ensure_postgres.sh`` starts. Fails the test when neither works."""
    url = os.environ.get("CAMTRACK_TEST_POSTGRES_URL")
    if not url:
        try:
            url = subprocess.run(["bash", str(_ROOT / "scripts/ensure_postgres.sh")], check=True, text=True,
                                 capture_output=True, timeout=300).stdout.strip()
        except (subprocess.SubprocessError, OSError) as e:
            pytest.fail(f"PostgreSQL is required (scripts/ensure_postgres.sh failed): {e}")
    import sqlalchemy

    try:
        eng = sqlalchemy.create_engine(url)
        with eng.connect() as c:
            c.execute(sqlalchemy.text("SELECT 1"))
        eng.dispose()
    except Exception as e:  # noqa: BLE001
        pytest.fail(f"PostgreSQL at {url} is unreachable: {e}")
    return url


@pytest.fixture
def fresh_postgres_url(postgres_url: str) -> Iterator[str]:
    """A new, empty database on the test server (dropped afterwards)."""
    import sqlalchemy

    name = f"camtrack_t_{secrets.token_hex(4)}"
    admin = sqlalchemy.create_engine(postgres_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as c:
        c.execute(sqlalchemy.text(f"CREATE DATABASE {name}"))
    base, _ = postgres_url.rsplit("/", 1)
    try:
        yield f"{base}/{name}"
    finally:
        with admin.connect() as c:
            c.execute(sqlalchemy.text(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)"))
        admin.dispose()


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """Each storage test runs on SQLite (a file) and on PostgreSQL (a fresh database)."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'store' / 'camtrack.db'}"
    return request.getfixturevalue("fresh_postgres_url")


@pytest.fixture(scope="module")
def browser():
    """Debian's headless chromium through playwright (``scripts/ensure_chromium.sh`` installs
    it; ``make test`` runs that first, so a missing browser fails here rather than skips)."""
    from playwright import sync_api

    from tests._live_server import CHROMIUM, CHROMIUM_ARGS

    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()
