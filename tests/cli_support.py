"""What the tests that run the real ``actdesign`` command share: where it is, the environment to run it in, and a
study that is valid but fails while it runs."""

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


#: A valid study whose redundant arm in a vertical plane is far too weak to hold itself: its evaluations are not
#: available (the static force sets are empty) and its design problem fails while running: the run writes the study
#: with the failure reported and exits 1, a batch marks it partial.
HEAVY_STUDY = """\
name: heavy
arm: {type: planar, lengths: [0.5, 0.4, 0.3], masses: [2.0, 1.5, 0.8], gravity: 9.81}
actuators:
  - {name: m1, joints: {joint1: 1}, limit: {value: 0.1, bounds: [0, 0.3]}}
  - {name: m2, joints: {joint2: 1}, limit: {value: 0.1, bounds: [0, 0.3]}}
  - {name: m3, joints: {joint3: 1}, limit: {value: 0.1, bounds: [0, 0.3]}}
postures: {type: list, angles: [[0, 30, 30]]}
evaluate: {measures: [MFE]}
optimize:
  - {name: hold, budget: 0.3, objective: {measure: MFE, index: w_m, representation: polytope}}
"""


#: A valid study that runs in a fraction of a second (``{name}`` is its name): two links, three actuators, two
#: postures, the MFE only.
QUICK_STUDY = """\
name: {name}
arm: {{type: planar, lengths: [0.5, 0.4], masses: [2.0, 1.5]}}
actuators:
  - {{name: m1, joints: {{joint1: 1}}, limit: 10}}
  - {{name: m2, joints: {{joint2: 1}}, limit: 10}}
  - {{name: b, joints: {{joint1: 1, joint2: 1}}, limit: 5}}
postures: {{type: list, angles: [[0, 30], [10, 60]]}}
evaluate: {{measures: [MFE]}}
"""
