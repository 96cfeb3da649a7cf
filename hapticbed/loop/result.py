"""What a run produced: its metrics, and its per-tick series (the column table's fields).

The series of a short run are held in memory; those of a recorded run are read back from its
.rrd when first asked for (`hapticbed.logs`), so an hour-long run costs no memory until a
series is used. Ground-truth task-space quantities are derived from MuJoCo's state (qpos,
qvel, actuator forces) by the functions below, which the loop also applies chunk by chunk.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hapticbed.loop.columns import FIELDS


# --- ground truth from MuJoCo's state (arrays of N ticks) ---------------------------------
def q_true(dev, qpos: np.ndarray) -> np.ndarray:
    return qpos[:, dev.qpos_adr]


def joint_torque(dev, actuator_force: np.ndarray) -> np.ndarray:
    """Motor torque actually applied at the joints (after lag), N m (or N)."""
    if hasattr(dev, "motor_generalized_force"):  # actuators not one per joint (maglev coils)
        return dev.motor_generalized_force(actuator_force[:, dev.motor_ids])
    return actuator_force[:, dev.motor_ids] * np.asarray(dev.motor_gear)


def f_applied(jac: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Force the motors apply at the handle, f = J^-T tau (true configuration); at a singular
    configuration (the five-bar folded or stretched) the least-squares force."""
    jt = np.transpose(jac, (0, 2, 1))
    try:
        return np.linalg.solve(jt, tau[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return np.einsum("nij,nj->ni", np.linalg.pinv(jt), tau)


def hand_force(dev, actuator_force: np.ndarray) -> np.ndarray | None:
    if not dev.has_hand:
        return None
    return actuator_force[:, dev.hand_spring_ids] + actuator_force[:, dev.hand_force_ids]


def power(dev, tau: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """Mechanical power the motors deliver, sum_i tau_i q'_i (> 0: energy into the system)."""
    return np.sum(tau * qvel[:, dev.dof_adr], axis=1)


def energy(p: np.ndarray, dt: float, carry: tuple[float, float] | None = None) -> np.ndarray:
    """Cumulative motor work, trapezoidal at the servo rate: E_0 = 0,
    E_i = E_(i-1) + (p_i + p_(i-1)) dt / 2. `carry` = (p, E) of the tick before `p[0]`
    (chunked: the same additions in the same order as over the whole run)."""
    if carry is None:
        return np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * dt)])
    p_prev, e_prev = carry
    terms = 0.5 * (p + np.concatenate([[p_prev], p[:-1]])) * dt
    return np.cumsum(np.concatenate([[e_prev], terms]))[1:]



def chunk_truth(dev, arrays: dict[str, np.ndarray], dt: float,
                carry: tuple[float, float] | None = None) -> dict[str, np.ndarray | None]:
    """The ground truth of one chunk of ticks from its qpos, qvel and actuator forces: the
    true configuration q, the Jacobian, x_true, v_true, the joint torque, f_applied, the motor
    power and cumulative energy (continued from `carry`, see `energy`) and the hand's force."""
    qpos, qvel, actf = arrays["qpos"], arrays["qvel"], arrays["actuator_force"]
    qt = q_true(dev, qpos)
    jac = dev.jacobian_batch(qt)
    tau = joint_torque(dev, actf)
    p = power(dev, tau, qvel)
    return {"q_true": qt, "jacobian": jac, "x_true": dev.fk_batch(qt),
            "v_true": np.einsum("nij,nj->ni", jac, qvel[:, dev.dof_adr]), "joint_torque": tau,
            "f_applied": f_applied(jac, tau), "power": p, "device_energy_j": energy(p, dt, carry),
            "hand_force": hand_force(dev, actf)}

class Result:
    """Everything a run produced. Series have one row per servo tick: `t`, the column table's
    fields (`q_meas`, `x_meas`, `v_est`, `f_cmd`, `tau_cmd`, `u_cmd`, `u_applied`, `qpos`,
    `qvel`, `actuator_force`), `channels` and the derived ground truth (`x_true`, `v_true`,
    `f_applied`, `joint_torque`, `device_energy_j`, `hand_force`, `depth`)."""

    def __init__(self, scenario, device, renderer, operator, n_ticks: int,
                 series: Callable[[str], np.ndarray], channels: Callable[[], dict[str, np.ndarray]],
                 diverged_at_s: float | None, wall_time_s: float, metrics: dict | None = None) -> None:
        self.scenario, self.device, self.renderer, self.operator = scenario, device, renderer, operator
        self.n_ticks = n_ticks
        self._series, self._channels = series, channels
        self._cache: dict[str, np.ndarray] = {}
        self.diverged_at_s = diverged_at_s
        self.wall_time_s = wall_time_s
        self.metrics: dict[str, object] = metrics or {}
        self.interactive = False
        self.interrupted = False  # stopped before its end (Loop.run's `stop`)
        self.recording = None  # the .rrd path when the run was recorded
        self.columns = None  # the column table (hapticbed.loop.columns) the series follow

    @classmethod
    def from_arrays(cls, scenario, device, renderer, operator, arrays: dict[str, np.ndarray],
                    channels: dict[str, np.ndarray], diverged_at_s, wall_time_s) -> Result:
        n = len(arrays["qpos"])
        return cls(scenario, device, renderer, operator, n, arrays.__getitem__, lambda: channels,
                   diverged_at_s, wall_time_s)

    def _get(self, name: str) -> np.ndarray:
        if name not in self._cache:
            self._cache[name] = self._series(name)
        return self._cache[name]

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.n_ticks) * self.scenario.servo_period_s

    @property
    def channels(self) -> dict[str, np.ndarray]:
        if "channels" not in self._cache:
            self._cache["channels"] = self._channels()
        return self._cache["channels"]

    # derived ground truth ----------------------------------------------------------------
    @property
    def q_true(self) -> np.ndarray:
        return q_true(self.device, self.qpos)

    @property
    def x_true(self) -> np.ndarray:
        return self.device.fk_batch(self.q_true)

    @property
    def v_true(self) -> np.ndarray:
        j = self.device.jacobian_batch(self.q_true)
        return np.einsum("nij,nj->ni", j, self.qvel[:, self.device.dof_adr])

    @property
    def joint_torque(self) -> np.ndarray:
        return joint_torque(self.device, self.actuator_force)

    @property
    def f_applied(self) -> np.ndarray:
        return f_applied(self.device.jacobian_batch(self.q_true), self.joint_torque)

    @property
    def device_power_w(self) -> np.ndarray:
        return power(self.device, self.joint_torque, self.qvel)

    @property
    def device_energy_j(self) -> np.ndarray:
        return energy(self.device_power_w, self.scenario.servo_period_s)

    @property
    def hand_force(self) -> np.ndarray | None:
        return hand_force(self.device, self.actuator_force)

    @property
    def depth(self) -> np.ndarray | None:
        return self.renderer.depth(self.x_true)

    # notebook API (hapticbed.api) ------------------------------------------------------
    def frame(self):
        """The per-tick series as a pandas DataFrame indexed by t_s (names carry units)."""
        from hapticbed import api

        return api.frame(self)

    @property
    def df(self):
        return self.frame()

    def plot(self, axes=None):
        """Depth/position, velocity, force and energy against time (a matplotlib Figure)."""
        from hapticbed import api

        return api.plot(self, axes)

    def log_to_rerun(self, path=None, recording=None, spawn: bool = False):
        """Log to Rerun: an .rrd `path`, an open `recording`, a spawned viewer or rr.init's."""
        from hapticbed import api

        return api.log_to_rerun(self, path, recording, spawn)


def _field(name: str) -> property:
    return property(lambda self: self._get(name), doc=f"The per-tick series `{name}` (hapticbed.loop.columns).")


for _name in FIELDS:
    setattr(Result, _name, _field(_name))
