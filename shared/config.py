"""One typed ``Settings`` for the whole of samara.

Settings are read from the environment (prefix ``SAMARA_``) and an optional ``.env`` file
only at the entry points (the CLI, the API app factory, the worker process); everything
below them receives the ``Settings`` object, never reads the environment itself.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from shared.schemas import Arch

DEFAULT_DATA_DIR = Path.home() / ".local" / "share" / "samara"
"""Where the embedded SQLite file, caches and run folders live unless configured."""

DEFAULT_NATURAL_LIBRARY = Path(__file__).resolve().parents[2] / "shared" / "seeds" / "natural5000"
"""The natural library of the paper's release, where a checkout has it beside it."""


class Limits(BaseSettings):
    """Ceilings on what one job may cost; the API and the schemas refuse specs past them."""

    model_config = SettingsConfigDict(env_prefix="SAMARA_LIMIT_", extra="ignore")

    max_grid: int = Field(128, description="largest lattice edge in cells")
    max_steps: int = Field(200_000, description="longest simulation in lattice steps")
    max_cost: float = Field(
        41**3 * 40_000 * 4,
        description="largest cell updates of one job (grid³ × steps on one level, SimulationSpec.cost)",
    )
    max_vertices: int = Field(50_000, description="largest mesh a user may upload or shoot")
    max_library_bytes: int = Field(
        64 * 2**20, description="largest library archive a user may register (samara library push)"
    )
    max_running_tasks: int = Field(8, description="running tasks per owner")
    max_iterations: int = Field(1000, description="optimiser iterations per task")


class Settings(BaseSettings):
    """Everything configurable about a samara process."""

    model_config = SettingsConfigDict(
        env_prefix="SAMARA_", env_file=".env", extra="ignore", env_nested_delimiter="__"
    )

    data_dir: Path = Field(DEFAULT_DATA_DIR, description="home of the SQLite file and caches")
    database_url: str | None = Field(
        None, description="SQLAlchemy URL; None means a SQLite file in data_dir"
    )
    redis_url: str = Field("redis://127.0.0.1:6379/0", description="Redis for the RQ queues")
    library_dirs: list[Path] = Field(
        default_factory=lambda: [DEFAULT_NATURAL_LIBRARY.parent],
        description="folders searched for seed libraries by name, besides the built-in one",
    )
    arch: Arch = Field("cpu", description="where workers fly their simulations")
    kernels: str = Field(
        "auto",
        description="the simulator backend of workers and one-off runs: auto or a name of "
        "shared.sim.backends.BACKENDS (native, taichi)",
    )
    cpu_threads: int | None = Field(
        None,
        ge=1,
        description="CPU threads of one simulation (native kernels, Taichi, torch); None = all "
        "cores. A worker runs its jobs on `samara worker --threads` (default 1) instead",
    )
    job_timeout_s: int = Field(3600, description="RQ timeout of one simulation job")
    job_retries: int = Field(2, description="RQ retries of a job that raised or was killed")
    result_ttl_s: int = Field(86_400, description="how long RQ keeps a finished job")
    lease_s: float = Field(120.0, description="a running sample silent this long is abandoned")
    heartbeat_s: float = Field(10.0, description="how often a worker refreshes its lease")
    poll_s: float = Field(0.5, description="how often the coordinator looks at the store")
    executor: Literal["rq", "inline"] = Field(
        "rq", description="how `samara serve` runs jobs: RQ workers, or inline in the server"
    )
    queue_prefix: str = Field("samara", description="prefix of the RQ queue names")
    job_kind: Literal["simulate", "noop"] = Field(
        "simulate", description="what a sample job runs: the flight simulation, or a no-op"
    )
    noop_seconds: float = Field(
        0.0, ge=0, description="how long a no-op job pretends to work (load and fault tests)"
    )
    straggler_s: float = Field(
        1800.0, description="an iteration still open this long goes on without its stragglers"
    )
    straggler_quorum: float = Field(
        0.5,
        ge=0,
        le=1,
        description="share of an iteration that must be in to go on without the rest",
    )
    shutdown_grace_s: float = Field(
        30.0, description="a worker told to stop finishes its job this long, then hands it back"
    )
    max_body_bytes: int = Field(1_000_000, description="largest request body the API accepts")
    api_host: str = Field("127.0.0.1", description="address `samara serve` binds")
    api_port: int = Field(8000, description="port `samara serve` binds")
    limits: Limits = Field(default_factory=Limits)

    @field_validator("kernels")
    @classmethod
    def _known_kernels(cls, name: str) -> str:
        if name == "auto":  # the default needs no look-up (nor the simulator's import)
            return name
        from shared.sim.backends import check_kernels

        return check_kernels(name)  # InvalidInput (a ValueError) naming the known ones

    def resolved_database_url(self) -> str:
        """The database URL, defaulting to the embedded SQLite file."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{self.data_dir / 'samara.db'}"
