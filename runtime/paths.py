"""Where data live: the recordings shipped with the package (`data/stickslip/`, installed as package data),
or the folder named by $IMPACTDAMPER_DATA for other data. No absolute paths: a fresh clone or a wheel
install finds its data through the installed package."""
from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from .params import InputError

DATA_ENV = "IMPACTDAMPER_DATA"


def packaged_data() -> Path:
    """The package's own data/ folder (the Colas et al. 2019 recordings, CeCILL-B)."""
    return Path(str(resources.files("impactdamper") / "data"))


def stickslip_data() -> Path:
    """Folder of the Colas et al. (2019) .mat recordings: $IMPACTDAMPER_DATA when set (a folder holding the
    same files, e.g. a newer copy of the dataset), else the copy installed with the package."""
    env = os.environ.get(DATA_ENV)
    if env:
        if not Path(env).is_dir():
            raise InputError(f"${DATA_ENV} = {env!r} is not a folder")
        return Path(env)
    return packaged_data() / "stickslip"
