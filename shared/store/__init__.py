"""The SQL store: tasks, samples (one row per job), optimiser states, API tokens, workers,
libraries by content.

``Store`` opens the database (SQLite file by default, Postgres through
``SAMARA_DATABASE_URL``) and runs the Alembic migrations; the repository modules
(``tasks``, ``samples``, ``tokens``, ``workers``, ``libraries``) work inside its transactions::

    store = Store.from_settings(settings)
    with store.session() as s:
        row = tasks.create_task(s, owner="ana", spec=spec)
"""

from shared.store.db import Store

__all__ = ["Store"]
