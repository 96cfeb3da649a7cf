"""Every scenario shipped in scenarios/ validates and runs through the CLI (issue 2, item 12);
short runs here (--set duration_s), the physics of each is tested elsewhere."""

from __future__ import annotations

import json

import pytest
from _cli_helpers import RUNNER, SCENARIOS

from hapticbed import metrics
from hapticbed.cli import main

FILES = sorted(SCENARIOS.glob("*.toml"))


def test_the_issue_scenarios_are_shipped():
    names = {f.stem for f in FILES}
    assert {"fivebar_wall_slow", "fivebar_wall_fast", "koul_falling_mass_stable",
            "koul_falling_mass_limit_cycle", "onedof_wall"} <= names


def test_all_validate():
    result = RUNNER.invoke(main, ["validate", *map(str, FILES)])
    assert result.exit_code == 0, result.output
    assert [line.split()[:2] for line in result.stdout.splitlines()] == [["ok", str(f)] for f in FILES]


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_runs(path, tmp_path):
    out = tmp_path / "out"
    result = RUNNER.invoke(main, ["run", str(path), "--out", str(out), "--set", "duration_s=0.04"])
    assert result.exit_code == 0, result.output
    doc = json.loads((out / f"{path.stem}.json").read_text())
    assert doc["scenario"]["name"] == path.stem  # the file's name is the scenario's name
    assert doc["servo_ticks"] == 40 and set(doc["metrics"]) == set(metrics.NAMES)
    assert doc["metrics"]["diverged"] is False
    assert (out / f"{path.stem}.rrd").stat().st_size > 0
