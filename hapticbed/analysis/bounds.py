"""Analytic stability bounds of the sampled 1-DOF virtual wall (python-control).

The loop hapticbed runs, per servo tick k at t = kT (hapticbed/loop.py):
    y_k = x(kT)                        sample at the tick's start (ideal encoder here)
    v_k = V(z) y_k                     the scenario's velocity estimator
    u_k = -(K y_k + B v_k)             the wall (inside it), E(z) = K + B V(z)
    applied over [(k+n)T, (k+n+1)T)    n ticks of delay, then the zero-order hold
    m x'' + b x' = u                   the device (models/onedof.xml)

so the plant seen by the controller is the ZOH discretisation P(z) of 1/(m s^2 + b s)
(python-control `c2d(..., "zoh")`, Franklin/Powell ch. 4) and the closed loop's
characteristic polynomial is

    z^n D_p(z) D_v(z) + N_p(z) (K D_v(z) + B N_v(z)) = 0,        P = N_p/D_p, V = N_v/D_v

(1 + z^-n E(z) P(z) = 0, Gil et al. 2004). The exact stability boundary K_max(B) is the
smallest K > 0 at which a root reaches |z| = 1, found by a scan and bisection to 1e-9
relative. The Colgate & Schenkel (1997) passivity condition for the backward-difference
wall is b > K T / 2 + |B|, i.e. K < 2 (b - |B|) / T.

`plant="semi_implicit"` replaces the exact ZOH plant by MuJoCo's Euler/implicitfast sub-step
map (v' = (m v + h u)/(m + h b), x' = x + h v', N sub-steps of h per tick), which is the
discrete system those integrators actually simulate; RK4 follows the exact plant closely.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy import linalg


@dataclass(frozen=True)
class Loop1Dof:
    """The linear sampled loop: device (m, b), servo period T, delay n, estimator V(z)."""

    mass_kg: float
    damping_n_s_per_m: float
    period_s: float
    delay_ticks: int = 0
    estimator: tuple[np.ndarray, np.ndarray] | None = None  # (num, den) of V(z) in z
    plant: str = "zoh"  # "zoh" (exact continuous plant) or "semi_implicit" (MuJoCo Euler)
    substeps: int = 10

    def plant_tf(self) -> control.TransferFunction:
        """P(z) from the held force u_k to the sampled position y_k."""
        m, b, t = self.mass_kg, self.damping_n_s_per_m, self.period_s
        if self.plant == "zoh":
            sysc = control.ss([[0.0, 1.0], [0.0, -b / m]], [[0.0], [1.0 / m]], [[1.0, 0.0]], [[0.0]])
            return control.ss2tf(control.c2d(sysc, t, method="zoh"))
        if self.plant != "semi_implicit":
            raise ValueError(f"plant: expected 'zoh' or 'semi_implicit', got {self.plant!r}")
        h = t / self.substeps
        a = np.array([[1.0, h * m / (m + h * b)], [0.0, m / (m + h * b)]])
        g = np.array([[h * h / (m + h * b)], [h / (m + h * b)]])
        phi, gam = np.eye(2), np.zeros((2, 1))
        for _ in range(self.substeps):
            phi, gam = a @ phi, a @ gam + g
        return control.ss2tf(control.ss(phi, gam, [[1.0, 0.0]], [[0.0]], t))

    def estimator_tf(self) -> control.TransferFunction:
        """V(z) from sampled position to estimated velocity (default: backward difference)."""
        if self.estimator is None:
            return control.tf([1.0, -1.0], [self.period_s, 0.0], self.period_s)
        num, den = self.estimator
        return control.tf(num, den, self.period_s)

    def characteristic(self, k: float, b_virtual: float) -> np.ndarray:
        """Coefficients (descending powers of z) of the closed-loop characteristic polynomial."""
        p, v = self.plant_tf(), self.estimator_tf()
        npol, dpol = _poly(p)
        nv, dv = _poly(v)
        zn = np.zeros(self.delay_ticks + 1)
        zn[0] = 1.0
        lhs = np.polymul(zn, np.polymul(dpol, dv))
        rhs = np.polymul(npol, np.polyadd(k * dv, b_virtual * nv))
        return np.polyadd(lhs, rhs)

    def loop_tf(self, k: float, b_virtual: float) -> control.TransferFunction:
        """L(z) = z^-n (K + B V(z)) P(z): the open loop, negative unit feedback."""
        t = self.period_s
        delay = control.tf([1.0], [1.0] + [0.0] * self.delay_ticks, t)
        return delay * (k + b_virtual * self.estimator_tf()) * self.plant_tf()

    def spectral_radius(self, k: float, b_virtual: float) -> float:
        """Largest closed-loop pole magnitude (< 1: asymptotically stable)."""
        return float(np.max(np.abs(np.roots(self.characteristic(k, b_virtual)))))

    def max_stable_stiffness(self, b_virtual: float, k_hi: float = 1e9) -> float:
        """K_max(B): the first K > 0 at which the loop loses stability (0 if unstable near 0)."""
        p, v = self.plant_tf(), self.estimator_tf()
        npol, dpol = _poly(p)
        nv, dv = _poly(v)
        zn = np.zeros(self.delay_ticks + 1)
        zn[0] = 1.0
        base = np.polyadd(np.polymul(zn, np.polymul(dpol, dv)), b_virtual * np.polymul(npol, nv))
        kpart = np.polymul(npol, dv)

        def radius(k: float) -> float:
            return float(np.max(np.abs(np.roots(np.polyadd(base, k * kpart)))))

        ks = np.geomspace(1e-3, k_hi, 400)
        bad = [k for k in ks if radius(k) >= 1.0]
        if not bad:
            return math.inf
        hi = bad[0]
        below = ks[ks < hi]
        if below.size == 0:
            return 0.0
        lo = float(below[-1])
        for _ in range(200):
            mid = math.sqrt(lo * hi)
            if radius(mid) < 1.0:
                lo = mid
            else:
                hi = mid
            if hi / lo - 1.0 < 1e-10:
                break
        return lo


def _poly(sys: control.TransferFunction) -> tuple[np.ndarray, np.ndarray]:
    num = np.atleast_1d(np.squeeze(np.asarray(sys.num[0][0], dtype=float)))
    den = np.atleast_1d(np.squeeze(np.asarray(sys.den[0][0], dtype=float)))
    num = np.trim_zeros(num, "f") if np.any(num) else np.zeros(1)
    return num, den


def passivity_stiffness(damping_n_s_per_m: float, b_virtual: float, period_s: float) -> float:
    """Colgate & Schenkel (1997): passive iff b > K T/2 + |B|, so K_pass = 2 (b - |B|)/T (>= 0)."""
    return max(0.0, 2.0 * (damping_n_s_per_m - abs(b_virtual)) / period_s)


def kalman_velocity_tf(period_s: float, process_noise: float, measurement_noise: float):
    """Steady-state V(z) of the constant-velocity Kalman filter (hapticbed.estimation.Kalman):
    x_k = (I - L H) F x_(k-1) + L y_k, v_k = [0 1] x_k, with L from the discrete Riccati
    equation. The loop's filter is time-varying and converges to this within a few ticks."""
    from hapticbed.estimation import kalman_matrices

    f, h, q, r = kalman_matrices(period_s, process_noise, measurement_noise)
    p = linalg.solve_discrete_are(f.T, h.T, q, r)
    gain = p @ h.T / float((h @ p @ h.T + r)[0, 0])
    a = (np.eye(2) - gain @ h) @ f
    c = np.array([[0.0, 1.0]])
    sys = control.ss(a, gain, c @ a, c @ gain, period_s)
    return _poly(control.ss2tf(sys))


def estimator_of(scenario) -> tuple[np.ndarray, np.ndarray] | None:
    """(num, den) of V(z) for the scenario's estimator block; None = backward difference."""
    from hapticbed.estimation import butter_lowpass

    e, t = scenario.estimator, scenario.servo_period_s
    if e.type == "difference":
        return None
    if e.type == "filtered_difference":
        bf, af = butter_lowpass(e.order, e.cutoff_hz, 1.0 / t)
        return np.polymul([1.0, -1.0], bf), np.polymul([t, 0.0], af)
    if e.type == "kalman":
        r = e.measurement_noise
        if r is None:
            res = scenario.sensing.linear_resolution_m
            r = max(res * res / 12.0 + scenario.sensing.noise_std ** 2, 1e-14)
        return kalman_velocity_tf(t, e.process_noise, r)
    raise ValueError(f"estimator.type: no linear model for {e.type!r}")


def onedof_loop(scenario, plant: str = "zoh") -> Loop1Dof:
    """The linear model of a 1-DOF scenario (device block `onedof`, payload included)."""
    d = scenario.device
    if d.model != "onedof":
        raise ValueError(f"device.model: analytic bounds need 'onedof', got {d.model!r}")
    return Loop1Dof(
        mass_kg=d.mass_kg + d.payload_kg, damping_n_s_per_m=d.damping_n_s_per_m,
        period_s=scenario.servo_period_s, delay_ticks=scenario.servo.delay_ticks,
        estimator=estimator_of(scenario), plant=plant, substeps=scenario.substeps)


def bounds(scenario, b_virtual: float) -> dict[str, float | None]:
    """Exact K_max and the passivity stiffness for a 1-DOF scenario; None for other devices.
    The exact bound ignores what the linear model has not: quantization, Coulomb friction,
    saturation, the unilateral contact and noise."""
    if scenario.device.model != "onedof":
        return {"analytic_max_stiffness_n_per_m": None, "passivity_max_stiffness_n_per_m": None}
    lp = onedof_loop(scenario)
    # Colgate & Schenkel's condition is for the undelayed backward-difference wall; with a
    # delay line or another estimator it does not apply (None).
    plain = scenario.servo.delay_ticks == 0 and scenario.estimator.type == "difference"
    return {
        "analytic_max_stiffness_n_per_m": lp.max_stable_stiffness(b_virtual),
        "passivity_max_stiffness_n_per_m": passivity_stiffness(
            scenario.device.damping_n_s_per_m, b_virtual, scenario.servo_period_s) if plain else None,
    }
