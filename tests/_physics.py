"""Shared helpers of the physics tests: scenarios from plain dicts, devices, closure gap."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from hapticbed import devices, scenario

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def make(**sections) -> scenario.Scenario:
    """A validated Scenario from keyword sections (name defaults to 'test')."""
    data = {"name": "test", **sections}
    return scenario.Scenario.model_validate(data)


def load(name: str, **overrides) -> scenario.Scenario:
    """A shipped scenario with dotted-key overrides."""
    return scenario.load(SCENARIOS / f"{name}.toml", overrides)


def fivebar(**device):
    """A compiled FiveBar device (and its model, data) from device parameters."""
    s = make(device={"model": "fivebar", **device})
    dev = devices.build(s)
    m, d = dev.compile()
    return dev, m, d


def closure_gap_m(m: mujoco.MjModel, d: mujoco.MjData) -> float:
    """Distance between the two points the closure <connect> joins (link 3 tip, link 4 tip),
    from the compiled anchors (eq_data[0:3] in body 1, eq_data[3:6] in body 2)."""
    eq = m.equality("closure").id
    b1, b2 = m.eq_obj1id[eq], m.eq_obj2id[eq]
    p1 = d.xpos[b1] + d.xmat[b1].reshape(3, 3) @ m.eq_data[eq, 0:3]
    p2 = d.xpos[b2] + d.xmat[b2].reshape(3, 3) @ m.eq_data[eq, 3:6]
    return float(np.linalg.norm(p1 - p2))
