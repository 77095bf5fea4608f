"""Where the read-only shared inputs live: ../shared beside the checkout (as in CI)."""

import os
from pathlib import Path

SHARED = Path(os.environ.get("MIRA_SHARED", Path(__file__).resolve().parents[2] / "shared"))
MOVINGAI_DIR = SHARED / "maps" / "movingai"
