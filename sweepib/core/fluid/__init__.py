"""The fluid: the FFT projection solver (:mod:`.solver`), how a coupling's force enters it
(:mod:`.forcing`) and its FFT plans (:mod:`.plans`)."""
from .plans import SHIPPED_WISDOM, cache_dir, shipped_wisdom
from .solver import FluidSolver

__all__ = ["FluidSolver", "SHIPPED_WISDOM", "cache_dir", "shipped_wisdom"]
