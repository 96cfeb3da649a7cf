"""The maglev flotor's structural modes (models/maglev.xml) against Berkelman et al. (1995):
the paper's maximum gains (23 N/mm, 0.165 N s/mm; 0.83 N m/deg, 0.0047 N m s/deg) "limited by
excitation of structural resonances", the notches at 30 and 50 Hz (ribbon cables), and the
rigid variant (models/maglev_rigid.xml) keeping the rigid flotor's bounds.

Tolerances: the modes were chosen so that with every axis at the paper's gains the exact bound
puts K_max 3.5 % above the paper's stiffness (models/maglev.xml); "at the margin" is tested as
stable at 1.0x and unstable at 1.1x, in K at the paper's B and in B at the paper's K. The
notch: an undamped absorber's anti-resonance is at sqrt(k/m) exactly; its 3 % damping and the
other modes shift the response's minimum by well under 1 Hz (grid 0.05 Hz). The notches are
shallow in the open-loop plant (20 g cables against a 0.96 kg flotor at 3 % damping): a dip of
more than 0.5 dB below the response 3 Hz either side."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import ROOT

from hapticbed import scenario as scn
from hapticbed.analysis import bounds, linearize

AXES = ("x", "y", "z", "rx", "ry", "rz")
HOVER = ROOT / "scenarios" / "maglev_hover.toml"


def _model(axis: int, flotor: str = "flexible") -> linearize.Model:
    return linearize.Model(scn.load(HOVER, {"device.flotor": flotor}), axis)


@pytest.mark.parametrize("axis", range(6), ids=AXES)
def test_paper_gains_sit_at_the_structural_margin(axis):
    model = _model(axis)
    k, b = linearize.gains_of(model.scenario.environment, axis)
    assert bounds.stable_at(model, k, b)
    assert not bounds.stable_at(model, 1.1 * k, b)  # more stiffness: the mode goes
    assert not bounds.stable_at(model, k, 1.1 * b)  # more damping too: a damping maximum
    k_max = bounds.boundary(model, b, k).k_max
    b_max = bounds.max_stable_damping(model, k, b)
    assert 1.0 < k_max / k < 1.1
    assert 1.0 < b_max / b < 1.1


def test_rigid_flotor_has_no_such_limit():
    model = _model(2, "rigid")
    k, b = linearize.gains_of(model.scenario.environment, 2)
    assert bounds.stable_at(model, 1.1 * k, b) and bounds.stable_at(model, k, 1.1 * b)
    # the rigid flotor's bound at the paper's damping: 249.5 kN/m (sampling and estimator alone)
    assert bounds.boundary(model, b, k).k_max == pytest.approx(249461.0, rel=1e-4)


def _z_response(flotor: str, freqs_hz: np.ndarray) -> np.ndarray:
    """|G(e^jwT)| of the servo-period plant from the coils' vertical wrench to the sensed z."""
    model = _model(2, flotor)
    lin = model.linearize(23000.0, 165.0)
    plant = model.plant(lin.q_eq, lin.u_eq)
    a, b, c = (np.asarray(m) for m in (plant.A, plant.B, plant.C))
    w = np.linalg.pinv(model.device.current_to_wrench)[:, 2]  # currents of a unit vertical force
    t = model.period_s
    eye = np.eye(a.shape[0])
    return np.array([abs(c[2] @ np.linalg.solve(np.exp(2j * math.pi * f * t) * eye - a, b @ w))
                     for f in freqs_hz])


def test_cable_notches_at_30_and_50_hz():
    f = np.arange(20.0, 60.0, 0.05)
    flex, rigid = _z_response("flexible", f), _z_response("rigid", f)
    ratio = flex / rigid
    for f_notch in (30.0, 50.0):
        sel = np.abs(f - f_notch) < 4.0
        f_min = f[sel][np.argmin(ratio[sel])]
        assert abs(f_min - f_notch) < 1.0
        side = np.interp([f_min - 3.0, f_min + 3.0], f, ratio).mean()
        assert 20 * math.log10(ratio[sel].min() / side) < -0.5  # a dip below its flanks


def _ring(res, t0: float, t1: float) -> tuple[float, float]:
    """(frequency, RMS) of the fast part of the grip's x in [t0, t1): x minus its 9-tick moving
    mean (removes the slow closed-loop and hand motion), peak of the zero-padded spectrum."""
    t, x = res.t, res.x_true[:, 0]
    sel = (t >= t0) & (t < t1)
    fast = (x[sel] - np.convolve(x[sel], np.ones(9) / 9, mode="same"))[5:-5]
    spec = np.abs(np.fft.rfft(fast * np.hanning(fast.size), n=8192))
    freq = np.fft.rfftfreq(8192, t[1] - t[0])
    band = freq > 20.0
    return float(freq[band][np.argmax(spec[band])]), float(fast.std())


def test_collision_rings_the_structural_mode():
    from hapticbed.loop import Loop

    s = scn.load(ROOT / "scenarios" / "maglev_collision.toml")
    res = Loop(s.with_(**{"record.enabled": False})).run()
    assert res.metrics["stable"]
    # the linearised loop in contact (the wall moved behind the flotor: same gains, same hand)
    model = linearize.Model(s.with_(**{"environment.offset_m": -0.0005}))
    k, b = linearize.gains_of(s.environment)
    pole = bounds._Poles(model.linearize(k, b), k).dominant(k)
    f_mode = abs(np.angle(pole)) / (2 * math.pi * s.servo_period_s)
    f_early, a_early = _ring(res, 0.1, 0.3)
    f_late, a_late = _ring(res, 0.3, 0.5)
    assert abs(f_early - f_mode) < 2.0 and abs(f_late - f_mode) < 2.0  # 2 Hz: the 0.2 s window
    assert a_late < a_early  # it decays: |z| < 1
    rigid = Loop(s.with_(**{"record.enabled": False, "device.flotor": "rigid"})).run()
    assert _ring(rigid, 0.1, 0.3)[1] < 0.2 * a_early  # the rigid flotor does not ring


def test_closed_loop_response_has_the_notches():
    """Fig. 3's notches in maglev_freqresp's exact closed loop (freqresp.for_run on the
    linearised plant, no simulation): a minimum within 1.5 Hz of 30 and of 50 Hz, more than
    1 dB below the response 3 Hz either side. 1.5 Hz: next to the 30 Hz anti-resonance sits the
    cable's closed-loop resonance (29.5 Hz), which skews the minimum upward."""
    from types import SimpleNamespace

    from hapticbed.analysis import freqresp
    from hapticbed.loop import Loop

    s = scn.load(ROOT / "scenarios" / "maglev_freqresp.toml")
    lp = Loop(s)
    run = SimpleNamespace(scenario=s, device=lp.device, renderer=lp.renderer)
    f = np.arange(20.0, 60.0, 0.05)
    db = 20 * np.log10(np.abs(freqresp.for_run(run, f)[0]))
    for f_notch in (30.0, 50.0):
        sel = np.abs(f - f_notch) < 4.0
        i = np.argmin(db[sel])
        f_min = f[sel][i]
        assert abs(f_min - f_notch) < 1.5
        assert db[sel][i] < np.interp([f_min - 3.0, f_min + 3.0], f, db).min() - 1.0


@pytest.mark.parametrize("payload_kg", [0.0, 1.0])
def test_run_starts_with_the_structure_deflected_as_in_hover(payload_kg):
    """The coils carry the flotor (and any payload on the shell), so the structure's spring
    carries only the sensed body's weight: flex_z = m_sensed g / k_z, whatever the payload."""
    from hapticbed.loop import Loop

    lp = Loop(scn.load(HOVER, {"device.payload_kg": payload_kg}))
    m, d = lp.model, lp.data
    j = m.joint("flex_z").id
    sensed = m.body_mass[m.body("flotor").id]  # the cables' weight is the stator's (gravcomp)
    want = sensed * -m.opt.gravity[2] / m.jnt_stiffness[j]
    assert d.qpos[m.jnt_qposadr[j]] == pytest.approx(want, rel=1e-3)
