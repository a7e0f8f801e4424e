"""Lookup in the project's registries (task kinds, optimisers, mass models, experiments)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar

from shared.errors import UnknownKey

T = TypeVar("T")


def lookup(registry: Mapping[str, T], name: str, what: str, known: str = "known") -> T:
    """``registry[name]``, or :class:`UnknownKey` saying ``unknown {what} 'name'; {known}:``
    and the registered names, so that every registry refuses a name the same way."""
    try:
        return registry[name]
    except KeyError:
        raise UnknownKey(f"unknown {what} {name!r}; {known}: {', '.join(registry)}") from None
