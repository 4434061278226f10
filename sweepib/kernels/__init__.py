"""Numba kernels: the only jitted code in sweepib.

Each module holds ``@njit(cache=True)`` kernels that take arrays and scalars
only and write into preallocated outputs, next to a plain NumPy reference of
the same computation (suffix ``_reference``) that the tests compare against.
``fastmath`` is never used, so NaNs stay visible to the stability monitor.
"""
