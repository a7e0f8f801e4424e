"""The error types: one root, and every error survives a trip between processes."""

from __future__ import annotations

import pickle

import pytest

from shared import errors


def _instances() -> list[errors.SamaraError]:
    return [
        errors.SimulationDiverged("mach", 5600, "lattice Mach 0.449 > 0.4"),
        errors.InfeasibleDesign("self-intersection", "the shape meets itself in 3 pairs"),
        errors.InvalidInput("weights must sum to at most 2"),
    ]


@pytest.mark.parametrize("error", _instances(), ids=lambda e: type(e).__name__)
def test_an_error_pickles_with_its_message_and_fields(error: errors.SamaraError) -> None:
    # a process pool hands a child's exception to its parent by pickling it
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error) and str(back) == str(error)
    assert vars(back) == vars(error)
    assert isinstance(back, errors.SamaraError)
