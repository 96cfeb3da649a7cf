"""Force/torque sensor at the handle (Kwon & Song Fig. 4: "the force that a user exerts or
feels is measured by the force/torque sensor installed at the end-effector").

A real MuJoCo `force` sensor between the operator's hand and the device: the hand's actuators
(spring-damper and push, devices.base.Device.add_hand) are moved onto a site `ft` of the hand
body, which is welded to the handle, so the sensor on that site measures the interaction force
between the hand (its mass included: F_act - m_h a) and the handle, exactly what a sensor
between grip and linkage sees. Without a hand mass a massless grip body carries the site.
The sensor's site-frame reading is rotated into the world and projected on the device's task
axes; as configured, seeded Gaussian noise is added and the result quantised (mid-tread, like
the encoders). It is read once per servo tick, before the renderer, and offered to every block
through `ctx.tick[3]` (task-space force the operator applies to the handle, N); recorded as the
channels `ft_<axis>`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

AXES = ("x", "y", "z")


class ForceSensorParams(BaseModel):
    """`[force_sensor]`: enabled when the operator is a hand (there is a force to measure).
    `resolution_n` 0 = ideal; `noise_std_n` Gaussian noise per axis, N."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    enabled: bool = True
    resolution_n: float = Field(0.0, ge=0)
    noise_std_n: float = Field(0.0, ge=0)


class ForceSensor:
    """Build with the scenario's params; `prepare(device)` before the model is compiled,
    `reset(ctx, seed)` after; then `read(k)` each tick."""

    def __init__(self, cfg: ForceSensorParams) -> None:
        self.cfg = cfg
        self.active = False
        self.channels: tuple[str, ...] = ()
        self.values: list[float] = []

    def prepare(self, device) -> None:
        if not self.cfg.enabled or not getattr(device, "_hand_added", False):
            return
        spec = device.spec
        try:
            body = spec.body("hand")
        except Exception:  # noqa: BLE001 - MjSpec raises on a missing name in some versions
            body = None
        if body is None:
            handle = spec.site("handle")
            body = handle.parent.add_body(name="ft_grip", pos=handle.pos)
        body.add_site(name="ft", pos=[0.0, 0.0, 0.0], size=[0.004, 0, 0])
        for i in range(device.n_task):
            for kind in ("hand_spring", "hand_force"):
                spec.actuator(f"{kind}{i}").target = "ft"
        s = spec.add_sensor(name="handle_ft", type=mujoco.mjtSensor.mjSENS_FORCE,
                            objtype=mujoco.mjtObj.mjOBJ_SITE, objname="ft")
        del s
        self.active = True

    def reset(self, ctx, seed: int) -> None:
        dev = ctx.device
        n = dev.n_task
        self.zero = [0.0] * n
        self.values = self.zero
        self.channels = tuple(f"ft_{AXES[i]}" for i in range(n)) if self.active else ()
        if not self.active:
            return
        m, d = dev.model, dev.data
        self.data = d
        self.adr = int(m.sensor_adr[m.sensor("handle_ft").id])
        self.site = int(m.site("ft").id)
        self.axes = [tuple(float(c) for c in a) for a in dev.task_axes]
        self.res = self.cfg.resolution_n
        self.inv = 1.0 / self.res if self.res > 0 else 0.0
        sd = self.cfg.noise_std_n
        rng = np.random.default_rng([seed, 3])  # own stream: the encoders' noise is unchanged
        self.noise = rng.normal(0.0, sd, size=(ctx.n_ticks + 1, n)).tolist() if sd > 0 else None

    def read(self, k: int) -> list[float]:
        """Force the operator applies to the handle, task axes, N (as the controller sees it)."""
        if not self.active:
            return self.zero
        d = self.data
        a = self.adr
        f0, f1, f2 = d.sensordata[a:a + 3].tolist()
        r = d.site_xmat[self.site].tolist()
        # The sensor gives the force of the parent (handle) on the child (hand) in the site
        # frame; the hand pushes the handle with its opposite.
        w = (-(r[0] * f0 + r[1] * f1 + r[2] * f2), -(r[3] * f0 + r[4] * f1 + r[5] * f2),
             -(r[6] * f0 + r[7] * f1 + r[8] * f2))
        out = [ax[0] * w[0] + ax[1] * w[1] + ax[2] * w[2] for ax in self.axes]
        if self.noise is not None:
            out = [o + e for o, e in zip(out, self.noise[k])]
        if self.res:
            floor, res, inv = math.floor, self.res, self.inv
            out = [res * floor(o * inv + 0.5) for o in out]
        self.values = out
        return out
