"""Output files: written atomically, so a failed run never leaves a half-written file behind."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0o022)  # the only way to read it is to set it; put it straight back
    os.umask(mask)
    return mask


def write_atomic(path, data):
    """Write text or bytes via a temporary file in the same folder, then rename over `path`.

    Missing folders are made (the tool's own output trees); a path the user typed is checked before the run by
    `check_output_file`. The file gets the permissions an ordinary new file would (0666 less the umask:
    usually 0644), not mkstemp's 0600."""
    path = Path(path)
    if path.is_dir():
        from .params import InputError

        raise InputError(f"{path}: is a folder; the output needs a file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb" if isinstance(data, bytes) else "w") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def check_output_file(path, option):
    """A user's output file: its folder must exist (a mistyped path is an error, not a new folder), and it must not
    be a folder itself. Checked before the run, so a long computation is not lost at the end."""
    from .params import InputError

    path = Path(path)
    if path.is_dir():
        raise InputError(f"{option} {path}: is a folder; the output needs a file name")
    if not path.parent.is_dir():
        raise InputError(f"{option} {path}: the folder {str(path.parent)!r} does not exist (create it first)")
