"""The registries' names for the contracts' checks: what a spec's entry point puts into its
validation context (:func:`shared.schemas.validation_context`).

The contracts (:mod:`shared.schemas`) know no registry, so that they sit below everything;
this module answers their :class:`~shared.schemas.Vocabulary` from the registries that own
the names: the task kinds of :data:`shared.tasks.catalog.TASKS` and the mass models of
:data:`shared.sim.masses.MASS_MODELS`. Where a spec enters the system (the API's request
bodies, task files, the CLI's options, a job's payload) it is validated with
:func:`entry_context`; read back from the store, it was checked when it entered.
"""

from __future__ import annotations

from typing import Any

from shared.schemas import validation_context
from shared.sim.masses import get_mass_model
from shared.tasks.catalog import get_task


class RegistryVocabulary:
    """:class:`~shared.schemas.Vocabulary` over the project's registries."""

    def check_task_kind(self, kind: str) -> None:
        get_task(kind)  # UnknownKey naming the known kinds

    def check_mass_model(self, name: str) -> None:
        get_mass_model(name)  # UnknownKey naming the known models


VOCABULARY = RegistryVocabulary()
"""The one vocabulary: the registries are module-level, so it holds no state."""


def entry_context(seed_keys: Any = None, limits: Any = None) -> dict[str, Any]:
    """The validation context of a spec where it enters: the registries' names, and the
    library's seed keys and the limits where given."""
    return validation_context(seed_keys, limits, VOCABULARY)
