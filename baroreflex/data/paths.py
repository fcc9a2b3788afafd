"""Where the shared real recordings live: ``$BAROINV_SHARED_DATA`` or ``<repo>/../shared/data``."""

from __future__ import annotations

import os
from pathlib import Path


def shared_data_dir() -> Path | None:
    """The shared data folder, or None when it is absent (tests then skip, saying so)."""
    env = os.environ.get("BAROINV_SHARED_DATA")
    candidate = Path(env) if env else Path(__file__).resolve().parents[2].parent / "shared" / "data"
    return candidate if candidate.is_dir() else None
