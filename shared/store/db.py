"""The database handle: engine, transactions, migrations at start-up.

SQLite (the embedded default) is opened in WAL mode with a busy timeout, and write
transactions begin ``IMMEDIATE``: a worker process and the coordinator both write the same
file, and a deferred transaction that later wants to write can fail at once with
``database is locked`` instead of waiting its turn.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.exc import ArgumentError, OperationalError
from sqlalchemy.orm import Session, sessionmaker

from shared.config import Settings
from shared.errors import ConfigurationError

SQLITE_BUSY_TIMEOUT_S = 30.0
"""How long a SQLite writer waits for another one before giving up."""

_BEGIN_OPTION = "samara_sqlite_begin"

POSTGRES_CONNECT_ARGS: dict[str, Any] = {
    "connect_timeout": 10,
    "keepalives": 1,
    "keepalives_idle": 10,
    "keepalives_interval": 5,
    "keepalives_count": 3,
    "tcp_user_timeout": 20_000,
}
"""libpq settings of every Postgres connection. A worker on another machine whose link to
the database goes away would otherwise wait in a query for the kernel's retransmission
timeout (about 15 minutes) before its heartbeat or result write heard of it; with these it
hears within about 20 s (unanswered data, ``tcp_user_timeout`` in ms) or 25 s (an idle
connection's keepalives), and tries again on a fresh connection."""


def _sqlite_engine(url: str) -> Engine:
    parsed = make_url(url)
    if parsed.database and parsed.database != ":memory:":
        Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
    engine = create_engine(url, connect_args={"timeout": SQLITE_BUSY_TIMEOUT_S})

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_conn: Any, _record: Any) -> None:
        # Let SQLAlchemy, not the driver, decide when transactions begin (see do_begin).
        dbapi_conn.isolation_level = None
        cursor = dbapi_conn.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA synchronous=NORMAL")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.execute(f"PRAGMA busy_timeout={int(SQLITE_BUSY_TIMEOUT_S * 1000)}")
        cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn: Any) -> None:
        conn.exec_driver_sql(f"BEGIN {conn.get_execution_options().get(_BEGIN_OPTION, '')}")

    return engine


def make_engine(url: str) -> Engine:
    """An engine for ``url``, tuned for the store's access pattern."""
    try:
        backend = make_url(url).get_backend_name()
    except ArgumentError as exc:
        raise ConfigurationError(f"database URL is not valid: {exc}") from None
    if backend == "sqlite":
        return _sqlite_engine(url)
    return create_engine(
        url,
        pool_pre_ping=True,
        pool_size=5,
        max_overflow=10,
        connect_args=POSTGRES_CONNECT_ARGS if backend == "postgresql" else {},
    )


class Store:
    """The SQL store: hands out transactions; the repository modules work inside them.

    ``with store.session() as s:`` is one write transaction (committed on exit, rolled back
    on error); ``store.reader()`` a read-only one that never blocks writers on SQLite.
    """

    def __init__(self, url: str) -> None:
        self.url = url
        self.engine = make_engine(url)
        writer = self.engine
        if self.engine.dialect.name == "sqlite":
            writer = self.engine.execution_options(**{_BEGIN_OPTION: "IMMEDIATE"})
        self._writer = sessionmaker(writer, expire_on_commit=False)
        self._reader = sessionmaker(self.engine, expire_on_commit=False)

    @classmethod
    def from_settings(cls, settings: Settings, *, migrate: bool = True) -> Store:
        """Open the configured database, bringing its schema up to date when ``migrate``;
        ConfigurationError (the URL without its password, and the driver's reason) when the
        database does not answer."""
        store = cls(settings.resolved_database_url())
        if migrate:
            try:
                store.migrate()
            except OperationalError as exc:
                store.dispose()
                shown = store.engine.url.render_as_string(hide_password=True)
                reason = str(exc.orig).strip().splitlines()[0] if exc.orig else str(exc)
                raise ConfigurationError(f"cannot open the database {shown}: {reason}") from None
        return store

    def migrate(self) -> None:
        """Apply every pending Alembic migration."""
        from shared.store.migrations import upgrade

        upgrade(self.engine)

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A write transaction."""
        with self._writer.begin() as session:
            yield session

    @contextmanager
    def reader(self) -> Iterator[Session]:
        """A read transaction (closed, not committed, on exit: it must not write).

        Rows read stay readable afterwards (they are detached, not expired).
        """
        with self._reader() as session:
            yield session

    def dispose(self) -> None:
        """Close every pooled connection."""
        self.engine.dispose()
