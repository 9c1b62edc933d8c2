"""numba's ``njit`` and ``cfunc``, caching to a user cache directory, and plain Python where numba is missing.

The cache folder of a function is fixed when it is decorated, so these decorators set it for that moment only: the
package directory may be read-only (site-packages), and the user's own numba configuration is left alone.

numba keys its cache on the decorated function's own file. The kernels also freeze constants of other modules
(struct offsets from MuJoCo's headers, the plugin state layout, the packed-parameter layout), so the folder is
named by a fingerprint of all of them: another MuJoCo or another version of this package compiles afresh. Inside
it, a kernel's files are found by its module's place in this package (:class:`PackageCacheLocator`), not by where
the package lies: a wheel of the same sources, or a moved checkout, loads what a clone compiled.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

from auv_mujoco.outputs import user_cache

try:
    import numba
except ImportError:  # the kernels then run as plain Python: slow, same numbers
    numba = None

HYDRO = Path(__file__).resolve().parent


def cache_dir() -> str:
    """``$NUMBA_CACHE_DIR`` if the user set one, else ``$XDG_CACHE_HOME/auv_mujoco/numba`` (``~/.cache/...``)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    return user_cache("numba")


@functools.cache
def fingerprint() -> str:
    """Hash of everything the compiled code freezes: this package's hydrodynamics sources (every module, in every
    subpackage) and MuJoCo's headers and version."""
    return sources_fingerprint(Path(__file__).parent)


def sources_fingerprint(root: Path) -> str:
    """:func:`fingerprint` of the hydrodynamics sources under ``root`` (every ``*.py``, by path relative to it)."""
    import mujoco

    h = hashlib.sha256(mujoco.__version__.encode())
    headers = Path(mujoco.__file__).parent / "include" / "mujoco"
    sources = sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)
    for path, name in [(p, p.relative_to(root).as_posix()) for p in sources] + [(p, p.name) for p in
                                                                                 sorted(headers.glob("*.h"))]:
        h.update(name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


try:
    from numba.core.caching import CacheImpl, UserProvidedCacheLocator
except ImportError:  # no numba, or another layout of its caching module: numba's own locators then
    CacheImpl = UserProvidedCacheLocator = None

if UserProvidedCacheLocator is not None:
    class PackageCacheLocator(UserProvidedCacheLocator):
        """numba's user-folder locator, with a module's files under its path inside this package (``hydro_plugin``,
        ``hydro_model``, ...) where numba would hash the folder's absolute path. numba still checks each file's
        content hash (its source stamp), and the fingerprint folder everything the kernels freeze from other
        modules."""

        @classmethod
        def get_suitable_cache_subpath(cls, py_file):
            folder = Path(py_file).resolve().parent
            if not folder.is_relative_to(HYDRO):
                return super().get_suitable_cache_subpath(py_file)
            return "_".join(("hydro",) + folder.relative_to(HYDRO).parts)

#: numba's own locator list with ours in place of its user-folder one: where that folder cannot be written, the next
#: locator that can, in numba's order (None: numba's own list).
LOCATORS = None if UserProvidedCacheLocator is None else ",".join(
    f"{__name__}.PackageCacheLocator" if c is UserProvidedCacheLocator else f"{c.__module__}.{c.__qualname__}"
    for c in CacheImpl._locator_classes)


def _decorate(make, fn):
    saved = numba.config.CACHE_DIR, numba.config.CACHE_LOCATOR_CLASSES
    numba.config.CACHE_DIR = os.path.join(cache_dir(), fingerprint())
    if LOCATORS:
        numba.config.CACHE_LOCATOR_CLASSES = LOCATORS
    try:
        return make(fn)
    finally:
        numba.config.CACHE_DIR, numba.config.CACHE_LOCATOR_CLASSES = saved


def njit(**options):
    """``numba.njit(**options)`` with its cache in :func:`cache_dir`; the function itself without numba."""
    if numba is None:
        return lambda fn: fn
    return lambda fn: _decorate(numba.njit(**options), fn)


def cfunc(signature, **options):
    """``numba.cfunc(signature, **options)`` with its cache in :func:`cache_dir` (numba required)."""
    return lambda fn: _decorate(numba.cfunc(signature, **options), fn)
