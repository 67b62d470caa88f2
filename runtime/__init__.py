"""Numerics at run time.

numba's on-disk cache keys a function on its own source file only: a kernel that calls a changed
function in another file would load stale machine code. So the cache lives in a folder named by a
hash of all runtime/ and generated/ sources; any change to either starts a fresh cache. A
NUMBA_CACHE_DIR set by the user is respected.
"""
import hashlib
import os
from pathlib import Path


def _cache_dir():
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for folder in (here, here.parent / "generated"):
        for f in sorted(folder.glob("*.py")):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "impactdamper"
    return base / f"numba-{h.hexdigest()[:16]}"


if not os.environ.get("NUMBA_CACHE_DIR"):
    import numba.core.config as _cfg

    _cfg.CACHE_DIR = str(_cache_dir())
