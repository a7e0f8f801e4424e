"""Run the Alembic migrations of ``alembic/`` from code (at start-up of serve, run, tests)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from sqlalchemy import Engine

from shared.errors import ConfigurationError

if TYPE_CHECKING:
    from alembic.config import Config

ALEMBIC_DIR = Path(__file__).resolve().parents[2] / "alembic"
"""The migration scripts, at the top of the checkout (beside ``alembic.ini``)."""


def alembic_config(engine: Engine | None = None) -> Config:
    """An Alembic ``Config`` pointing at the project's scripts (and at ``engine``'s URL)."""
    from alembic.config import Config

    if not (ALEMBIC_DIR / "env.py").exists():
        raise ConfigurationError(f"migration scripts not found at {ALEMBIC_DIR}")
    cfg = Config()
    cfg.set_main_option("script_location", str(ALEMBIC_DIR))
    if engine is not None:
        # ConfigParser interpolates %: a percent-encoded URL (a socket path, a password)
        # would be refused without doubling them
        url = engine.url.render_as_string(hide_password=False)
        cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return cfg


def upgrade(engine: Engine, revision: str = "head") -> None:
    """Bring the schema behind ``engine`` to ``revision``."""
    from alembic import command

    cfg = alembic_config(engine)
    with engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, revision)


def current_revision(engine: Engine) -> str | None:
    """The revision the database is at (None for an empty database)."""
    from alembic.runtime.migration import MigrationContext

    with engine.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()
