"""Where shared data lives: $IMPACTDAMPER_DATA, else ../shared/data/stickslip beside the checkout,
else the workplace's /work/shared (a CI checkout may sit elsewhere)."""
from __future__ import annotations

import os
from pathlib import Path


def stickslip_data() -> Path | None:
    here = Path(__file__).resolve().parents[1]
    for c in (os.environ.get("IMPACTDAMPER_DATA"), here.parent / "shared" / "data" / "stickslip",
              Path("/work/shared/data/stickslip")):
        if c and Path(c).is_dir():
            return Path(c)
    return None
