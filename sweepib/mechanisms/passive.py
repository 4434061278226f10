"""No driving at all: the control case (walls held, fluid must stay at rest)."""
from __future__ import annotations

from dataclasses import dataclass

from . import register
from .base import Mechanism


@dataclass(frozen=True)
class PassiveParams:
    pass


@register
class Passive(Mechanism):
    """The racetrack with no pump: rigid tethers, a passive elastic heart."""

    name = "passive"
    Params = PassiveParams
