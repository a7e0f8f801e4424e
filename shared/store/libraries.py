"""Libraries registered by content: each canonical archive stored once, under its digest."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from sqlalchemy import select
from sqlalchemy.dialects.postgresql import insert as pg_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert
from sqlalchemy.orm import Session, load_only

from shared.errors import NotFound
from shared.store.models import LibraryRow

if TYPE_CHECKING:
    from pathlib import Path

    from shared.shapes.library_cache import LibraryCache
    from shared.store.db import Store

_WITHOUT_ARCHIVE = load_only(
    LibraryRow.digest,
    LibraryRow.name,
    LibraryRow.seeds,
    LibraryRow.vertices,
    LibraryRow.size,
    LibraryRow.owner,
    LibraryRow.created_at,
)
"""Every column but the archive: listings never read megabytes they do not show."""


def put_library(
    session: Session,
    *,
    digest: str,
    archive: bytes,
    name: str,
    seeds: int,
    vertices: int,
    owner: str,
    now: float | None = None,
) -> bool:
    """Store the archive under ``digest`` unless it is there already; whether it was new.

    Two concurrent registrations of the same library both succeed and one row is kept.
    """
    values = {
        "digest": digest,
        "archive": archive,
        "name": name,
        "seeds": seeds,
        "vertices": vertices,
        "size": len(archive),
        "owner": owner,
        "created_at": time.time() if now is None else now,
    }
    insert = pg_insert if session.get_bind().dialect.name == "postgresql" else sqlite_insert
    result = session.execute(
        insert(LibraryRow).values(**values).on_conflict_do_nothing(index_elements=["digest"])
    )
    return bool(getattr(result, "rowcount", 0))


def library_info(session: Session, digest: str) -> LibraryRow | None:
    """The row of ``digest`` without its archive (None: not registered)."""
    return session.scalars(
        select(LibraryRow).options(_WITHOUT_ARCHIVE).where(LibraryRow.digest == digest)
    ).one_or_none()


def get_archive(session: Session, digest: str) -> bytes:
    """The archive stored under ``digest``; NotFound when none is."""
    data = session.scalars(select(LibraryRow.archive).where(LibraryRow.digest == digest)).first()
    if data is None:
        raise NotFound(f"library sha256:{digest} is not registered")
    return bytes(data)


def list_libraries(session: Session) -> list[LibraryRow]:
    """Every registered library (without archives), oldest first."""
    rows = session.scalars(
        select(LibraryRow).options(_WITHOUT_ARCHIVE).order_by(LibraryRow.created_at)
    )
    return list(rows)


def cache_from_store(store: Store, folder: Path, max_bytes: int) -> LibraryCache:
    """A library cache under ``folder`` that fetches what it lacks from ``store``."""
    from shared.shapes.library_cache import LibraryCache

    def fetch(digest: str) -> bytes:
        with store.reader() as s:
            return get_archive(s, digest)

    return LibraryCache(folder, fetch, max_bytes)
