"""Shared fixtures: the natural-seed library beside the checkout, temporary folders."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHARED_SEEDS = Path(__file__).resolve().parents[1].parent / "shared" / "seeds"
"""The paper's natural library, laid beside the checkout (``../shared/seeds``)."""

REQUIRE_SEEDS = "SAMARA_REQUIRE_SEEDS"
"""Set to 1 (CI does, where the library is always present): a test that needs the natural
library fails without it instead of skipping, so that no physics check goes quietly unrun."""


@pytest.fixture(scope="session")
def seeds_dir() -> Path:
    """``../shared/seeds``, or skip (fail under ``SAMARA_REQUIRE_SEEDS=1``): the natural
    library is user data, not project content."""
    if not (SHARED_SEEDS / "natural5000" / "momenta.npz").exists():
        missing = f"natural-seed library not found at {SHARED_SEEDS} (../shared/seeds)"
        if os.environ.get(REQUIRE_SEEDS) == "1":
            pytest.fail(f"{missing}; {REQUIRE_SEEDS}=1 requires it")
        pytest.skip(missing)
    return SHARED_SEEDS
