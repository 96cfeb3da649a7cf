"""Kwon & Song five-bar (models/fivebar.xml): coaxial active joints, equal links L.

With zero base length and equal links the linkage is a rhombus (Kwon & Song Fig. 1):
    P = L (cos q1 + cos q2, sin q1 + sin q2)
    J = L [[-sin q1, -sin q2], [cos q1, cos q2]]
The passive joints follow from the closure: q3 = q2 - q1 (link 3 on link 1), q4 = q1 - q2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Annotated, Literal

import mujoco
import numpy as np
from pydantic import Field

from hapticbed.devices.base import Device
from hapticbed.registry import Block, ConfigError, devices

LINK_M = 0.200  # Kwon & Song: all four links 200 mm ("2 mm" in the extraction)


@devices.register
class FiveBarParams(Block):
    """Scenario `[device] model = "fivebar"`. Gravity: Kwon & Song's device lies horizontal;
    Koul et al.'s stands vertical (y up) with gravity in the plane."""

    model: Literal["fivebar"]
    payload_kg: Annotated[float, Field(ge=0)] = 0.0
    gravity: Literal["horizontal", "vertical", "off"] = "horizontal"
    initial_handle_m: tuple[float, float] = (0.0, 0.2)
    initial_velocity_m_per_s: tuple[float, float] = (0.0, 0.0)
    motor_time_constant_s: Annotated[float, Field(ge=0)] = 0.007
    motor_torque_limit_n_m: Annotated[float, Field(gt=0)] = 4.44
    joint_damping_n_m_s_per_rad: Annotated[float, Field(ge=0)] | None = None
    joint_coulomb_n_m: Annotated[float, Field(ge=0)] | None = None
    closure_solref_s: Annotated[float, Field(gt=0, le=0.1)] = 0.0005

    def build(self, physics) -> FiveBar:
        return FiveBar(self, physics)


class FiveBar(Device):
    name = "fivebar"
    model_file = "fivebar.xml"
    n_task = 2
    sensed_joints = ("q1", "q2")
    motors = ("motor1", "motor2")
    task_axes = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    # Motor-rotor turns per joint turn: 4.3:1 reducer (guess, see fivebar.xml) x 5:1 pulleys.
    encoder_ratio = 4.3 * 5.0

    def customize(self, spec: mujoco.MjSpec) -> None:
        c = self.cfg
        spec.option.gravity = {
            "horizontal": [0.0, 0.0, -9.81],  # Kwon & Song: the device lies in a horizontal plane
            "vertical": [0.0, -9.81, 0.0],  # Koul et al.: the plane is vertical, y up
            "off": [0.0, 0.0, 0.0],
        }[c.gravity]
        for name in ("motor1", "motor2"):
            a = spec.actuator(name)
            a.ctrlrange = [-c.motor_torque_limit_n_m, c.motor_torque_limit_n_m]
            if c.motor_time_constant_s > 0:
                a.dynprm[0] = c.motor_time_constant_s
            else:
                a.dyntype = mujoco.mjtDyn.mjDYN_NONE
        for name in ("q1", "q2"):
            j = spec.joint(name)
            if c.joint_damping_n_m_s_per_rad is not None:
                j.damping = [c.joint_damping_n_m_s_per_rad, 0.0, 0.0]  # linear term only
            if c.joint_coulomb_n_m is not None:
                j.frictionloss = c.joint_coulomb_n_m
        spec.equality("closure").solref = [c.closure_solref_s, 1.0]
        self.add_payload(spec, "payload", c.payload_kg)

    def set_initial_state(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        q1, q2 = inverse_kinematics(*self.cfg.initial_handle_m)
        j = m.joint
        d.qpos[m.jnt_qposadr[j("q1").id]] = q1
        d.qpos[m.jnt_qposadr[j("q2").id]] = q2
        d.qpos[m.jnt_qposadr[j("q3").id]] = q2 - q1
        d.qpos[m.jnt_qposadr[j("q4").id]] = q1 - q2
        v = self.cfg.initial_velocity_m_per_s
        if any(v):
            (a, b), (c, e) = self.jacobian((q1, q2))
            det = a * e - b * c
            qd1 = (e * v[0] - b * v[1]) / det
            qd2 = (-c * v[0] + a * v[1]) / det
            d.qvel[m.jnt_dofadr[j("q1").id]] = qd1
            d.qvel[m.jnt_dofadr[j("q2").id]] = qd2
            d.qvel[m.jnt_dofadr[j("q3").id]] = qd2 - qd1
            d.qvel[m.jnt_dofadr[j("q4").id]] = qd1 - qd2

    def fk(self, q: Sequence[float]) -> list[float]:
        q1, q2 = q[0], q[1]
        return [LINK_M * (math.cos(q1) + math.cos(q2)), LINK_M * (math.sin(q1) + math.sin(q2))]

    def jacobian(self, q: Sequence[float]) -> list[list[float]]:
        s1, c1, s2, c2 = math.sin(q[0]), math.cos(q[0]), math.sin(q[1]), math.cos(q[1])
        return [[-LINK_M * s1, -LINK_M * s2], [LINK_M * c1, LINK_M * c2]]

    def kinematics(self, q: Sequence[float], qd: Sequence[float]):
        s1, c1, s2, c2 = math.sin(q[0]), math.cos(q[0]), math.sin(q[1]), math.cos(q[1])
        a, b, c, e = -LINK_M * s1, -LINK_M * s2, LINK_M * c1, LINK_M * c2
        return ([c + e, -a - b], [a * qd[0] + b * qd[1], c * qd[0] + e * qd[1]],
                [[a, b], [c, e]])

    def joint_torque(self, jm: list[list[float]], f: Sequence[float]) -> list[float]:
        (a, b), (c, e) = jm
        return [a * f[0] + c * f[1], b * f[0] + e * f[1]]

    def fk_batch(self, q: np.ndarray) -> np.ndarray:
        return LINK_M * np.stack([np.cos(q[:, 0]) + np.cos(q[:, 1]),
                                  np.sin(q[:, 0]) + np.sin(q[:, 1])], axis=1)

    def jacobian_batch(self, q: np.ndarray) -> np.ndarray:
        s, c = np.sin(q), np.cos(q)
        return LINK_M * np.stack([np.stack([-s[:, 0], -s[:, 1]], 1),
                                  np.stack([c[:, 0], c[:, 1]], 1)], 1)


def inverse_kinematics(x: float, y: float) -> tuple[float, float]:
    """Joint angles (q1 < q2, the working branch) that put the handle at (x, y)."""
    r = math.hypot(x, y)
    if not 0.0 < r < 2 * LINK_M:
        raise ConfigError(f"device.initial_handle_m: expected a reachable point (0 < |P| < "
                         f"{2 * LINK_M} m), got ({x:.3f}, {y:.3f}) m")
    phi = math.atan2(y, x)
    half = math.acos(r / (2 * LINK_M))
    return phi - half, phi + half
