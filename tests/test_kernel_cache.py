"""The kernel-cache guard (:mod:`hydroservo._kernel_cache`): numba keys a cached kernel on its own
file only, so the compiled loop, which inlines kernels of other files, would keep stale code after
an edit; the guard removes cached kernels compiled from other sources. Checked on a package of its
own in a temporary folder, so the suite's real cache is left alone."""

from __future__ import annotations

import numba
import pytest

from hydroservo import _kernel_cache as kc


@pytest.fixture
def package(tmp_path, monkeypatch):
    root = tmp_path / "pkg"
    (root / "sub").mkdir(parents=True)
    (root / "__init__.py").write_text("x = 1\n")
    (root / "sub" / "kern.py").write_text("def f():\n    return 1\n")
    for d in (root / "__pycache__", root / "sub" / "__pycache__"):
        d.mkdir()
        (d / "kern.f-1.py311.nbi").write_bytes(b"index")
        (d / "kern.f-1.py311.1.nbc").write_bytes(b"code")
        (d / "kern.cpython-311.pyc").write_bytes(b"pyc")
    monkeypatch.setattr(numba.core.config, "CACHE_DIR", str(tmp_path / "numba_cache"))
    return root


def _nb_files(root):
    return sorted(p.name for d in kc.cache_dirs(root) if d.is_dir() for p in d.iterdir() if p.suffix in (".nbi", ".nbc"))


def test_cached_kernels_of_unstamped_or_changed_sources_are_removed_and_only_they(package):
    assert len(_nb_files(package)) == 4
    assert kc.ensure_consistent(package) == 4  # no stamp: compiled from unknown sources
    assert _nb_files(package) == []
    assert (package / "sub" / "__pycache__" / "kern.cpython-311.pyc").is_file()  # Python's own cache stays
    stamp = (package / "__pycache__" / kc.STAMP_NAME).read_text().strip()
    assert stamp == kc.source_digest(package)

    (package / "sub" / "__pycache__" / "kern.f-1.py311.nbi").write_bytes(b"index")  # compiled from these sources
    assert kc.ensure_consistent(package) == 0 and len(_nb_files(package)) == 1  # unchanged sources: kept

    (package / "sub" / "kern.py").write_text("def f():\n    return 2\n")  # an edit in any file of the package
    assert kc.source_digest(package) != stamp
    assert kc.ensure_consistent(package) == 1 and _nb_files(package) == []


def test_the_cache_dirs_follow_numbas_locators(package, tmp_path):
    from numba.core.caching import InTreeCacheLocator, UserProvidedCacheLocator

    def f():
        return 1

    dirs = set(kc.cache_dirs(package))
    src = str(package / "sub" / "kern.py")
    assert {InTreeCacheLocator(f, src).get_cache_path(), UserProvidedCacheLocator(f, src).get_cache_path()} <= {
        str(d) for d in dirs}


def test_the_installed_package_is_stamped_with_its_own_sources():
    stamped = [d / kc.STAMP_NAME for d in kc.cache_dirs() if (d / kc.STAMP_NAME).is_file()]
    assert stamped, "import hydroservo stamps at least its in-tree caches"
    assert {p.read_text().strip() for p in stamped} == {kc.source_digest()}


def test_a_fresh_cache_directory_is_stamped_before_numba_fills_it(package, tmp_path):
    """NUMBA_CACHE_DIR empty (a cold run): its mirrors are made and stamped at once, so the kernels
    that run caches there survive the next import (a warm run) instead of being taken for stale."""
    primary = kc.primary_cache_dirs(package)
    assert all(str(d).startswith(str(tmp_path / "numba_cache")) for d in primary)
    assert not any(d.exists() for d in primary)
    kc.ensure_consistent(package)
    assert all((d / kc.STAMP_NAME).is_file() for d in primary)
    (primary[0] / "kern.f-1.py311.nbi").write_bytes(b"compiled now")  # what the cold run caches
    assert kc.ensure_consistent(package) == 0 and (primary[0] / "kern.f-1.py311.nbi").is_file()


def test_directories_made_during_the_process_are_stamped_at_exit(package):
    import shutil

    later = package / "sub" / "__pycache__"  # not numba's first choice here (NUMBA_CACHE_DIR is set)
    shutil.rmtree(later)
    kc.ensure_consistent(package)
    assert not later.exists()
    later.mkdir()  # made by numba during the process, as its fallback
    (later / "kern.f-1.py311.nbi").write_bytes(b"compiled now")
    kc.stamp_new_dirs(package, kc.source_digest(package))
    assert kc.ensure_consistent(package) == 0 and (later / "kern.f-1.py311.nbi").is_file()
