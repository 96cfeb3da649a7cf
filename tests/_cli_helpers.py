"""Shared helpers for the scenario/CLI tests: tiny scenario files and the click runner.

(Not a conftest.py, so that other test modules stay independent of it.)"""

from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"

# A 1-DOF device resting against a wall, 50 ticks: the smallest complete run.
ONEDOF = """\
name = "tiny"
duration_s = 0.05
[device]
model = "onedof"
initial_position_m = -0.001
[environment]
type = "wall"
normal = [-1.0]
offset_m = 0.0
stiffness_n_per_m = 2000.0
[operator]
type = "force"
profile = [[0.0, 0.0], [0.02, 3.0]]
"""

# The same 50 ticks on the five-bar (2-DOF), hand approaching a wall.
FIVEBAR = """\
name = "tiny_fivebar"
duration_s = 0.05
[device]
model = "fivebar"
initial_handle_m = [0.0, 0.2]
[estimator]
type = "filtered_difference"
cutoff_hz = 100.0
[environment]
type = "wall"
normal = [0.0, -1.0]
offset_m = -0.201
stiffness_n_per_m = 3000.0
[operator]
type = "hand"
[[operator.segments]]
kind = "approach"
direction = [0.0, 1.0]
speed_m_per_s = 0.1
duration_s = 0.05
"""


RUNNER = CliRunner()


def write(folder: Path, text: str, name: str = "s.toml") -> Path:
    """A scenario file `name` with `text` in `folder`."""
    p = folder / name
    p.write_text(text, encoding="utf-8")
    return p
