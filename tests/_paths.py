"""Where the shared reference data lie for the tests.

``../shared`` beside the repository, as on every developer machine and in CI (see
``../shared/README.md``); ``$SH_OPT_SHARED`` overrides it. Tests that need the data skip with
the path in the reason when it is absent.
"""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("SH_OPT_SHARED", REPO.parent / "shared"))
ABSIM = Path(os.environ.get("SH_OPT_ABSIM_DIR", SHARED / "data" / "absim"))
TPPLIB = SHARED / "tpplib"
