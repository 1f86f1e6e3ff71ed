"""What the tests that run the real ``actdesign`` command share: where it is and the environment to run it in."""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
_SCRIPT = Path(sys.executable).with_name("actdesign")
#: The console script of this environment, or the module when the script is not installed.
ACTDESIGN = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "optimize.cli"]


def cli_env() -> dict:
    """The process environment for a child ``actdesign``: no display, full-size studies."""
    env = dict(os.environ)
    env["MPLBACKEND"] = "Agg"
    env.pop("ACTDESIGN_REDUCED", None)
    return env
