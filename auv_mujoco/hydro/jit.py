"""numba's ``njit`` and ``cfunc``, caching to a user cache directory, and plain Python where numba is missing.

The cache folder of a function is fixed when it is decorated, so these decorators set it for that moment only: the
package directory may be read-only (site-packages), and the user's own numba configuration is left alone.
"""

from __future__ import annotations

import os

try:
    import numba
except ImportError:  # the kernels then run as plain Python: slow, same numbers
    numba = None


def cache_dir() -> str:
    """``$NUMBA_CACHE_DIR`` if the user set one, else ``$XDG_CACHE_HOME/auv_mujoco/numba`` (``~/.cache/...``)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "auv_mujoco", "numba")


def _decorate(make, fn):
    saved = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = cache_dir()
    try:
        return make(fn)
    finally:
        numba.config.CACHE_DIR = saved


def njit(**options):
    """``numba.njit(**options)`` with its cache in :func:`cache_dir`; the function itself without numba."""
    if numba is None:
        return lambda fn: fn
    return lambda fn: _decorate(numba.njit(**options), fn)


def cfunc(signature, **options):
    """``numba.cfunc(signature, **options)`` with its cache in :func:`cache_dir` (numba required)."""
    return lambda fn: _decorate(numba.cfunc(signature, **options), fn)
