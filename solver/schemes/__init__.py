"""Registry of cable schemes. Each scheme steps the (v, w) systems of all spans given T*(t).

A scheme is a small class with a common interface (see `base.CableScheme`); `get(name)` returns
the class and `names()` lists them, so tests can loop over every scheme.
"""

from __future__ import annotations

from solver.errors import InputError
from solver.schemes.ader import registered as ader_registered
from solver.schemes.base import CableScheme
from solver.schemes.modal import Modal
from solver.schemes.upwind import Upwind

_REGISTRY: dict[str, type[CableScheme]] = {Upwind.name: Upwind}
_REGISTRY.update({cls.name: cls for cls in ader_registered()})
_REGISTRY[Modal.name] = Modal


def names() -> list[str]:
    return sorted(_REGISTRY)


def get(name: str) -> type[CableScheme]:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise InputError(f"scheme must be one of {', '.join(names())}, got {name!r}") from None


def register(cls: type[CableScheme]) -> type[CableScheme]:
    _REGISTRY[cls.name] = cls
    return cls


__all__ = ["CableScheme", "get", "names", "register"]
