"""What the tests that run studies share: where the real ``actdesign`` command is, the environment to run it in,
a study that is valid but fails while it runs, a study's run in this process and its figures, and a report's
sections."""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg

from optimize.cli import main
from optimize.study.figures import build_figure
from optimize.study.loader import load_study
from optimize.study.runner import run_study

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


#: A 3-link arm under gravity with six mono-, bi- and tri-articular actuators bounded in [0, 60], and a worst-case
#: exact force problem (the polytope alone is evaluated).
GRAVITY_POLYTOPE_ONLY = """\
name: three_link_gravity
arm: {type: planar, lengths: [0.4, 0.35, 0.25], masses: [2.0, 1.5, 0.8], gravity: 9.81}
actuators:
  - {name: shoulder, joints: {joint1: 1}, limit: {value: 10, bounds: [0, 60]}}
  - {name: elbow, joints: {joint2: 1}, limit: {value: 10, bounds: [0, 60]}}
  - {name: wrist, joints: {joint3: 1}, limit: {value: 10, bounds: [0, 60]}}
  - {name: bi12, joints: {joint1: 1, joint2: 1}, limit: {value: 10, bounds: [0, 60]}}
  - {name: bi23, joints: {joint2: 1, joint3: 1}, limit: {value: 10, bounds: [0, 60]}}
  - {name: tri, joints: {joint1: 1, joint2: 1, joint3: 1}, limit: {value: 10, bounds: [0, 60]}}
designs:
  - {name: all_six}
postures: {type: grid, axes: {joint1: {start: -30, stop: 60, num: 4}, joint2: {start: 20, stop: 120, num: 4},
                              joint3: {start: 10, stop: 90, num: 3}}}
evaluate: {measures: [MFE], representations: [polytope]}
optimize:
  - {name: worst_case_force, start: all_six, budget: 60,
     objective: {measure: MFE, index: w_m, aggregate: min, representation: polytope}}
"""


def report_section(report: str, heading: str) -> str:
    """The text of one ``## heading`` section of a report."""
    m = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", report, re.S | re.M)
    assert m, f"no section {heading!r}"
    return m.group(1)


def run_cli(tmp_path: Path, text: str, name: str, *, process: bool = False
            ) -> tuple[subprocess.CompletedProcess, Path]:
    """``actdesign run`` of the study ``text``: through a real process, or (``process=False``) the command's
    ``main`` in this process, which spares the 5 s start-up of a child and runs the same code after it."""
    study = tmp_path / f"{name}.yaml"
    study.write_text(text)
    out = tmp_path / f"out-{name}"
    argv = ["run", str(study), "--out", str(out), "--no-figures"]
    if process:
        return subprocess.run(ACTDESIGN + argv, capture_output=True, text=True, env=cli_env(), timeout=300), out
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        rc = main(argv)
    return subprocess.CompletedProcess(argv, rc, stdout.getvalue(), stderr.getvalue()), out


def run_yaml_study(tmp_path: Path, study: dict, name: str = "figure_study"):
    """The run (:func:`~optimize.study.runner.run_study`) of the study ``{"name": name, **study}`` written as YAML."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"name": name, **study}, sort_keys=False))
    return run_study(load_study(path))


def study_figure(run, stem: str):
    """The figure ``stem`` of a study's run, drawn."""
    spec = next(s for s in run.study.study.figures if s.stem == stem)
    fig = build_figure(run, spec)
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig
