"""The store's engine, sessions and locking rules (SQLAlchemy 2).

SQLite (a file in the data dir, WAL journal so that worker processes write while the server
reads) by default; any SQLAlchemy URL works, PostgreSQL included. Worker processes open their own
engine on the same URL and write their job's progress and result themselves, so the server never
carries plan data through pipes and a crashed worker loses nothing already written.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from sqlalchemy import Engine, create_engine, event, func, select
from sqlalchemy.orm import Session, sessionmaker

from gpso.store.tables import Base, EventRow, JobRow, QueueRow

__all__ = ["Store"]


def _sqlite_pragmas(dbapi_conn: Any, _record: Any) -> None:
    cur = dbapi_conn.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA busy_timeout=10000")
    cur.execute("PRAGMA foreign_keys=ON")
    cur.close()
    # Transactions are begun by _sqlite_begin, not by the driver (which begins them only at the
    # first write, leaving a transaction's reads outside it).
    dbapi_conn.isolation_level = None


def _sqlite_begin(conn: Any) -> None:
    """BEGIN IMMEDIATE: a transaction takes the write lock when it starts (waiting for it up to
    the busy timeout), so that what it reads cannot change before it writes. A deferred one that
    read and then wrote would fail at once whenever another connection wrote in between."""
    conn.exec_driver_sql("BEGIN IMMEDIATE")


class Store:
    """One engine and its sessions; ``Store(url)`` creates the tables if they are missing."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.engine: Engine = create_engine(url, future=True)
        if self.engine.dialect.name == "sqlite":
            event.listen(self.engine, "connect", _sqlite_pragmas)
            event.listen(self.engine, "begin", _sqlite_begin)
        Base.metadata.create_all(self.engine)
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)
        with self.session() as s:  # the queue row, numbered past any job already stored
            if s.get(QueueRow, 1) is None:
                last = s.scalar(select(func.max(JobRow.number))) or 0
                s.add(QueueRow(id=1, last_number=last))

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A transaction: committed on success, rolled back on error."""
        with self._sessions.begin() as s:
            yield s

    @contextmanager
    def locked(self) -> Iterator[Session]:
        """A transaction that holds the queue lock from its start (the queue row FOR UPDATE;
        on SQLite every transaction already holds the write lock): transitions that read,
        decide and write (submit, claim) run one at a time across threads and processes."""
        with self._sessions.begin() as s:
            s.scalar(select(QueueRow).where(QueueRow.id == 1).with_for_update())
            yield s

    def next_number(self, s: Session) -> int:
        """The next job number, inside a ``locked()`` transaction."""
        row = s.get(QueueRow, 1)
        assert row is not None  # created with the tables
        row.last_number += 1
        return row.last_number

    def add_event(self, s: Session, job_id: str, kind: str, data: dict[str, Any]) -> None:
        s.add(EventRow(job_id=job_id, kind=kind, data=data))

    def dispose(self) -> None:
        self.engine.dispose()
