import os
import uuid

import pytest
from sqlalchemy import create_engine, text

POSTGRES = os.environ.get("IBTS_TEST_POSTGRES_URL")
"""An admin URL of a PostgreSQL server (e.g. postgresql+psycopg://postgres@localhost/postgres); .ci/run sets it."""


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request, tmp_path):
    """A fresh, empty database per test: SQLite always, PostgreSQL when a server is configured."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'db.sqlite3'}"
        return
    if not POSTGRES:
        if os.environ.get("IBTS_REQUIRE_POSTGRES") == "1":  # CI started a server: its tests must not vanish
            pytest.fail("IBTS_REQUIRE_POSTGRES=1 but IBTS_TEST_POSTGRES_URL is not set")
        pytest.skip("IBTS_TEST_POSTGRES_URL is not set")
    name = "ibts_test_" + uuid.uuid4().hex[:12]
    admin = create_engine(POSTGRES, isolation_level="AUTOCOMMIT", pool_pre_ping=True)  # outlives a restart
    with admin.connect() as connection:
        connection.execute(text(f'CREATE DATABASE "{name}"'))
    yield POSTGRES.rsplit("/", 1)[0] + "/" + name
    with admin.connect() as connection:
        connection.execute(text(f'DROP DATABASE "{name}" WITH (FORCE)'))
    admin.dispose()
