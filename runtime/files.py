"""Output files: written atomically, so a failed run never leaves a half-written file behind."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_atomic(path, data):
    """Write text or bytes via a temporary file in the same folder, then rename over `path`."""
    path = Path(path)
    if path.is_dir():
        from .params import InputError

        raise InputError(f"{path}: is a folder; the output needs a file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb" if isinstance(data, bytes) else "w") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
