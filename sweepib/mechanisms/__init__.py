"""Pumping mechanisms, registered by name.

A mechanism class has a frozen ``Params`` dataclass (its YAML keys under
``mechanism:``), a ``pericardium_default``, a ``validate(scene)`` hook, and,
when built on a model's structure, a list of extra ``forces`` and an
``update(t, X)`` that moves targets or sets stiffnesses for time t.
"""
from __future__ import annotations

MECHANISMS: dict[str, type] = {}


def register(cls):
    MECHANISMS[cls.name] = cls
    return cls


def get_mechanism(name: str):
    from ..errors import SceneError
    try:
        return MECHANISMS[name]
    except KeyError:
        raise SceneError(f"mechanism.name: unknown mechanism {name!r}; known: {sorted(MECHANISMS)}") from None


def _load_builtin():
    # importing a mechanism module registers it
    from . import impedance, neuromechanical, passive, peristalsis  # noqa: F401


_load_builtin()
