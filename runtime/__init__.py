"""Numerics at run time.

numba's on-disk cache keys a function on its own source file only: a kernel that calls a changed
function in another file would load stale machine code. So the cache lives in a folder named by a
hash of all runtime/ and generated/ sources; any change to either starts a fresh cache. The hash
includes the name the package is imported under: cached functions refer to their modules by name, and
the same files imported as another package (a copy on sys.path) would find entries they cannot load.
A NUMBA_CACHE_DIR set by the user is respected.
"""
import hashlib
import os
from pathlib import Path


def _cache_dir():
    h = hashlib.sha256(__name__.encode())
    here = Path(__file__).resolve().parent
    for folder in (here, here.parent / "generated"):
        for f in sorted(folder.glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "impactdamper"
    return base / f"numba-{h.hexdigest()[:16]}"


CACHES_KEPT = 4  # this version's cache and the three most recent others (a checkout switched back and forth)


def first_run() -> bool:
    """No compiled kernels cached yet for this version's sources (numba will compile as they are called)."""
    from numba.core.config import CACHE_DIR

    d = Path(CACHE_DIR) if CACHE_DIR else None
    return d is not None and not (d.is_dir() and any(d.iterdir()))


def prune_caches(keep=CACHES_KEPT):
    """Remove all but the `keep` most recently used numba-<hash> caches beside this version's (each source
    change starts a new one; dozens pile up on a developer's machine). Only the folders this module names."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    mine = _cache_dir()
    if not mine.parent.is_dir():
        return
    import shutil

    old = sorted((d for d in mine.parent.glob("numba-*") if d.is_dir() and d != mine),
                 key=lambda d: d.stat().st_mtime, reverse=True)
    for d in old[max(0, keep - 1):]:
        shutil.rmtree(d, ignore_errors=True)


if not os.environ.get("NUMBA_CACHE_DIR"):
    import numba.core.config as _cfg

    _cfg.CACHE_DIR = str(_cache_dir())
