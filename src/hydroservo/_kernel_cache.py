"""Keep numba's on-disk cache of hydroservo's kernels consistent with the package's sources.

numba keys a cached function on the stamp of its *own* source file only. The compiled loop
(:mod:`hydroservo.simulation.kernel`) inlines the kernels of the controllers, plants, signals and
metrics from other files, so after an edit of, say, ``controllers/fofa.py`` (or an upgrade that
leaves old cache files behind) the loop's cache still holds the old inlined code, and nothing
says so: a new field shifts the parameter slots and the runs read the wrong numbers.

:func:`ensure_consistent` runs once at ``import hydroservo``: it hashes every source file of the
package, and wherever a cache directory of the package's kernels holds a stamp of other sources
(or none), it removes the cached kernels there (``*.nbi``, ``*.nbc``: they compile again on first
use) and writes the stamp of these sources. Only numba's files in the package's own cache
directories are touched (numba's in-tree ``__pycache__``, ``NUMBA_CACHE_DIR`` and its user-wide
directory, which mirror the package's folders). ``HYDROSERVO_KEEP_KERNEL_CACHE=1`` skips the check.
"""

from __future__ import annotations

import atexit
import functools
import hashlib
import os
from pathlib import Path

__all__ = ["PACKAGE_ROOT", "STAMP_NAME", "source_digest", "primary_cache_dirs", "cache_dirs", "ensure_consistent",
           "stamp_new_dirs"]

PACKAGE_ROOT = Path(__file__).resolve().parent
#: The stamp file written into each cache directory.
STAMP_NAME = "hydroservo-sources.sha256"
_CACHE_SUFFIXES = (".nbi", ".nbc")


def _sources(root: Path) -> list[Path]:
    return sorted(Path(root).rglob("*.py"))


def _mirror(folder: Path) -> str:
    """The name numba gives a source folder's mirror inside a cache directory."""
    from numba.core import caching

    return caching._CacheLocator.get_suitable_cache_subpath(str(folder / "__init__.py"))


def source_digest(root: Path = PACKAGE_ROOT) -> str:
    """SHA-256 over the relative path and the bytes of every ``*.py`` file under ``root``."""
    h = hashlib.sha256()
    for p in _sources(root):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def primary_cache_dirs(root: Path = PACKAGE_ROOT) -> list[Path]:
    """The directories numba writes the package's kernels to first: the mirrors under
    ``NUMBA_CACHE_DIR`` where it is set, else each source folder's ``__pycache__``."""
    from numba.core import config

    folders = {p.parent for p in _sources(root)}
    if config.CACHE_DIR:
        return sorted(Path(config.CACHE_DIR) / _mirror(f) for f in folders)
    return sorted(f / "__pycache__" for f in folders)


def cache_dirs(root: Path = PACKAGE_ROOT) -> list[Path]:
    """Every directory where numba may cache a kernel defined under ``root``: for each source
    folder, its ``__pycache__``, its mirror under ``NUMBA_CACHE_DIR`` (if set) and under numba's
    user-wide cache directory (numba's own locators, :mod:`numba.core.caching`)."""
    from numba.misc.appdirs import AppDirs

    user_wide = Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)
    folders = {p.parent for p in _sources(root)}
    return sorted({*primary_cache_dirs(root), *(f / "__pycache__" for f in folders),
                   *(user_wide / _mirror(f) for f in folders)})


def _write_stamp(folder: Path, digest: str) -> None:
    tmp = folder / f".{STAMP_NAME}.{os.getpid()}"
    tmp.write_text(digest + "\n", encoding="utf-8")
    os.replace(tmp, folder / STAMP_NAME)  # atomic: another process reads the old or the new stamp


def ensure_consistent(root: Path = PACKAGE_ROOT) -> int:
    """Remove cached kernels compiled from other sources than ``root``'s; returns how many files
    were removed. Directories that cannot be read or written are left alone."""
    digest = source_digest(root)
    for folder in primary_cache_dirs(root):  # made and stamped now, so what numba caches there later is known
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            pass
    removed = 0
    for folder in cache_dirs(root):
        try:
            if not folder.is_dir():
                continue
            stamp = folder / STAMP_NAME
            if stamp.is_file() and stamp.read_text(encoding="utf-8").strip() == digest:
                continue
            for f in folder.iterdir():
                if f.suffix in _CACHE_SUFFIXES:
                    f.unlink(missing_ok=True)
                    removed += 1
            _write_stamp(folder, digest)
        except OSError:
            continue
    if root == PACKAGE_ROOT:
        _stamp_at_exit(digest)
    return removed


@functools.cache
def _stamp_at_exit(digest: str) -> None:
    """Register :func:`stamp_new_dirs` for the package once per process."""
    atexit.register(stamp_new_dirs, PACKAGE_ROOT, digest)


def stamp_new_dirs(root: Path, digest: str) -> None:
    """Stamp the cache directories numba created during this process (a fallback directory, for
    instance): what they hold was compiled from these sources."""
    for folder in cache_dirs(root):
        try:
            if folder.is_dir() and not (folder / STAMP_NAME).is_file():
                _write_stamp(folder, digest)
        except OSError:
            continue
