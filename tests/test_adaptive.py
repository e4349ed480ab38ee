"""Adaptive INDI (issue 14, ``ControllerOptions.adapt_effectiveness``): off by default and then
inert; on, it finds a damaged rotor and beats the fixed model after propeller damage.

Statistics over the held-out seeds 10–29 (10–109 for the bias; the estimator's settings were
chosen on seeds 0–2). Figures measured with ``scripts/adaptive_eval.py`` on these seeds are
quoted next to each bound. Where the issue gives a target, the bound is the target; where the
target is missed (1 % hover drift; 5 % within 0.5 s with the default 100 Hz IMU; τ_m estimate),
the test guards the measured value against regression and says so. README "Propeller damage
and adaptive INDI" gives every measured value.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import indiquad as iq
from indiquad.errors import ArgumentTypeError, FlightDivergedError
from indiquad.trajectories import Hover

ADAPT = iq.ControllerOptions(adapt_effectiveness=True)
TRAJ = iq.trajectories.Lissajous(0.9)
#: The issue's damage case: 30 % on motor 1 at t = 5 s.
DAMAGE = (iq.RotorFault(1, 5.0, 0.7),)
SEEDS = range(10, 30)
#: The default plant with the true mass, inertia, k_τ and k_μz equal to the model's: the
#: estimator's truth is then exactly the damage.
MATCHED = dict(mass_factor=1.0, inertia_factors=[1.0, 1.0, 1.0], k_tau_factors=[1.0] * 4, k_mu_z_factors=[1.0] * 4)


def _rms_cm(f: iq.Flight) -> float:
    return float(np.sqrt(np.mean(np.sum(f.position_error_m**2, axis=1)))) * 100


def _fly_all(plant: iq.Plant, opts: iq.ControllerOptions | None = None, traj=TRAJ) -> list:
    sc = [dict(trajectory=traj, plant=plant, seed=s, controller_options=opts) for s in SEEDS]
    return iq.simulate_many(sc, return_exceptions=True)


def test_option_is_off_by_default_and_typed() -> None:
    assert iq.ControllerOptions().adapt_effectiveness is False
    with pytest.raises(ArgumentTypeError) as e:
        iq.ControllerOptions(adapt_effectiveness=1)
    assert e.value.param == "adapt_effectiveness"


def test_off_logs_nominal_estimates_and_on_learns_within_bounds() -> None:
    plant = iq.Plant.default().replace(rotor_faults=DAMAGE)
    off = iq.simulate(TRAJ, plant=plant, seed=10, duration_s=8.0)
    assert np.all(off.effectiveness_est == 1.0) and np.all(off.torque_effectiveness_est == 1.0)
    on = iq.simulate(TRAJ, plant=plant, seed=10, duration_s=8.0, controller_options=ADAPT)
    est = np.hstack([on.effectiveness_est, on.torque_effectiveness_est])
    assert np.all((est >= 0.25) & (est <= 2.0))
    settle = on.time_s < 0.5  # the estimator waits for the filters to settle
    assert np.all(est[settle] == 1.0) and np.any(est[~settle] != 1.0)
    assert np.all(on.j_rz_scale_est == 1.0)  # J_rz is not estimated
    # The motor time constants: the model's when off, and during the settling; bounded when on.
    tau_m = iq.Quadrotor.default().motor_time_constant_s
    assert np.all(off.motor_time_constant_est_s == tau_m)
    tau = on.motor_time_constant_est_s
    assert np.all(tau[settle] == tau_m) and np.any(tau[~settle] != tau_m)
    assert np.all((tau >= 0.25 * tau_m) & (tau <= 2.0 * tau_m))


def test_the_motor_time_constant_is_estimated_within_ten_percent() -> None:
    # Issue 14 target: with the true tau_m x 1.5, the estimate within 10 %. Measured (end of
    # the k = 0.9 lap, seeds 10-29, 80 motors): +0.5 +- 3.0 %, max 7.1 %, 80/80 within 10 %
    # (x 1.0: +0.5 +- 2.9 %; x 0.5: +12.9 +- 2.9 %, 14/80, where the encoder's remaining delay
    # weighs more). The mean is held to 2x its measured value.
    tau = 1.5 * iq.Quadrotor.default().motor_time_constant_s
    plant = iq.Plant.default().replace(motor_time_constant_factor=1.5)
    err = np.array([f.motor_time_constant_est_s[-1] / tau - 1.0 for f in _fly_all(plant, ADAPT)])
    assert np.all(np.abs(err) <= 0.10), err
    assert abs(err.mean()) < 0.010, err.mean()


def test_adaptive_beats_the_fixed_model_after_propeller_damage() -> None:
    # Issue 14 target: the damaged adaptive lap below the damaged fixed-model lap and within
    # 1.2x the undamaged (fixed-model) lap. Measured (seeds 10-29): fixed 1.122 +- 0.030 cm,
    # adaptive 1.064 +- 0.023 cm, adaptive lower on 19/20 seeds, ratio to undamaged 1.033.
    damaged = iq.Plant.default().replace(rotor_faults=DAMAGE)
    fixed = np.array([_rms_cm(f) for f in _fly_all(damaged)])
    adaptive = np.array([_rms_cm(f) for f in _fly_all(damaged, ADAPT)])
    intact = np.array([_rms_cm(f) for f in _fly_all(iq.Plant.default())])
    assert adaptive.mean() < fixed.mean(), (adaptive, fixed)
    assert np.sum(adaptive < fixed) >= 18, (adaptive, fixed)
    assert adaptive.mean() <= 1.2 * intact.mean(), (adaptive, intact)


def test_the_damaged_rotor_is_found() -> None:
    # Matched plant, truth 0.7 on rotor 1 from t = 5 s. Measured (seeds 10-29): eta_1 averaged
    # over t >= 6 s 0.701 +- 0.011 (+0.2 %), the lowest of the four on 20/20 seeds; before the
    # damage (1 s <= t < 5 s) 0.986 +- 0.024. Bounds: the 3 % bias target.
    flights = _fly_all(iq.Plant.default().replace(rotor_faults=DAMAGE, **MATCHED), ADAPT)
    late = np.array([f.effectiveness_est[f.time_s >= 6.0].mean(axis=0) for f in flights])
    before = np.array([f.effectiveness_est[(f.time_s >= 1.0) & (f.time_s < 5.0), 0].mean() for f in flights])
    assert np.all(np.argmin(late, axis=1) == 0), late
    assert abs(late[:, 0].mean() - 0.7) < 0.03 * 0.7, late[:, 0]  # measured 0.001
    assert abs(before.mean() - 1.0) < 0.03, before  # measured 0.014


def _imu(rate_hz: float) -> iq.Plant:
    return iq.Plant.default().replace(imu_rate_hz=rate_hz, **MATCHED)


def test_the_estimate_converges_within_half_a_second_with_a_fast_imu() -> None:
    # Issue 14 target: within 5 % 0.5 s after 30 % damage at t = 5 s (k = 0.9). Met on average
    # with a 500 Hz IMU: relative error of eta_1 at t = 5.5 s 4.1 +- 2.1 % (13/20 seeds within
    # 5 %). With the default 100 Hz IMU, whose aliased rotor vibration biases the regression,
    # it is missed: 7.5 +- 3.2 % (3/20), guarded below at 1.3x its measured mean.
    for rate, bound in ((500.0, 0.05), (100.0, 0.10)):
        sc = [dict(trajectory=TRAJ, plant=_imu(rate).replace(rotor_faults=DAMAGE), seed=s, controller_options=ADAPT) for s in SEEDS]
        err = [abs(f.effectiveness_est[np.searchsorted(f.time_s, 5.5), 0] - 0.7) / 0.7 for f in iq.simulate_many(sc)]
        assert np.mean(err) < bound, (rate, np.mean(err))


def test_hover_drift_is_bounded_with_a_fast_imu() -> None:
    # Issue 14 target: no estimate drifts by more than 1 % in a 60 s hover. Missed in the
    # realistic plant, whose gusts, vibration and encoder noise excite the motors: max over the
    # flight of |eta - 1| with a 500 Hz IMU 5.4 +- 1.2 % (seeds 10-29), with the default 100 Hz
    # IMU 22.6 +- 8.1 %. Guarded here at 1.5x the 500 Hz mean on seeds 10-14; in the ideal plant
    # nothing moves at all (test_nothing_is_learnt_in_the_ideal_hover).
    drift = [
        np.max(np.abs(iq.simulate(Hover(), plant=_imu(500.0), seed=s, duration_s=60.0, controller_options=ADAPT).effectiveness_est - 1.0))
        for s in range(10, 15)
    ]
    assert np.mean(drift) < 0.08, drift


def test_bias_over_100_seeds_is_below_3_percent() -> None:
    # Issue 14 target: over 100 seeds the bias is below 3 %. Matched plant (truth 1), k = 0.9,
    # eta averaged over t >= 2 s, seeds 10-109. Measured: -0.79, -0.01, +2.20, +0.86 % (sd per
    # seed 1.7-2.0 %). The bound is the target.
    sc = [dict(trajectory=TRAJ, plant=iq.Plant.default().replace(**MATCHED), seed=s, controller_options=ADAPT) for s in range(10, 110)]
    mean = np.array([f.effectiveness_est[f.time_s >= 2.0].mean(axis=0) for f in iq.simulate_many(sc)])
    bias = mean.mean(axis=0) - 1.0
    assert np.all(np.abs(bias) < 0.03), bias


def test_a_constant_moment_is_absorbed_not_learnt() -> None:
    # Issue 14 target: a constant external moment biases no estimate by more than 2 %; INDI keeps
    # absorbing it. Measured (matched plant, (0.02, 0, 0.01) N m the whole lap, seeds 10-29): the
    # change of the time-averaged eta against the same seed without the moment, max over the
    # rotors, 2.47 +- 1.04 % (9/20 seeds within 2 %: missed narrowly on the mean). Guarded at
    # 1.2x the measured mean; the RMS with the moment (1.033 cm) stays within 2 % of the RMS
    # without it (1.033 cm).
    plant = iq.Plant.default().replace(**MATCHED)
    dist = (iq.Disturbance(0.0, 1e9, (0.0, 0.0, 0.0), (0.02, 0.0, 0.01)),)
    with_m = _fly_all(plant.replace(disturbances=dist), ADAPT)
    without = _fly_all(plant, ADAPT)
    late = lambda f: f.effectiveness_est[f.time_s >= 2.0].mean(axis=0)  # noqa: E731
    change = [np.max(np.abs(late(a) - late(b))) for a, b in zip(with_m, without)]
    assert np.mean(change) < 0.03, change
    rms_with = np.mean([_rms_cm(f) for f in with_m])
    rms_without = np.mean([_rms_cm(f) for f in without])
    assert rms_with < 1.02 * rms_without, (rms_with, rms_without)


def test_nothing_is_learnt_in_the_ideal_hover() -> None:
    # No excitation, no noise: every estimate stays exactly at 1 (the gate keeps P and theta).
    for s in (10, 11, 12):
        f = iq.simulate(Hover(), plant=iq.Plant.ideal(), seed=s, duration_s=10.0, controller_options=ADAPT)
        assert np.all(f.effectiveness_est == 1.0) and np.all(f.torque_effectiveness_est == 1.0)


@pytest.mark.parametrize("tau_factor", [0.5, 1.5])
@pytest.mark.parametrize("k", [1.125, 0.9])
def test_no_divergence_over_the_measured_tau_m_range(tau_factor: float, k: float) -> None:
    # Issue 14: "no divergence for tau_m x0.5-2.0 with adaptation on". Holds (seeds 10-29, max
    # error < 25 cm on every seed) at x0.5-1.5 for k = 1.125 and k = 0.9 with psi_dot = 0. It is
    # missed at x2.0 (20/20 diverged in every Table II column, as the fixed model) and at x1.5
    # with psi_dot = pi (20/20, as the fixed model).
    plant = iq.Plant.default().replace(motor_time_constant_factor=tau_factor)
    flights = _fly_all(plant, ADAPT, iq.trajectories.Lissajous(k))
    bad = [s for s, f in zip(SEEDS, flights) if isinstance(f, FlightDivergedError) or f.metrics.max_pos_err_m >= 0.25]
    assert not bad, bad


def test_default_stays_off_because_adaptive_is_worse_without_damage() -> None:
    # The default is off: adaptive INDI is not at least as good as the fixed model in every
    # Table II column. Measured (seeds 10-29, k = 0.9, psi_dot = 0): fixed 1.030 +- 0.026 cm,
    # adaptive 1.037 +- 0.022 cm, adaptive better on 8/20 seeds. If this fails, adaptive INDI may
    # have become good enough to be the default: re-measure every column (scripts/adaptive_eval.py).
    plant = iq.Plant.default()
    fixed = np.array([_rms_cm(f) for f in _fly_all(plant)])
    adaptive = np.array([_rms_cm(f) for f in _fly_all(plant, ADAPT)])
    assert adaptive.mean() > fixed.mean(), (adaptive.mean(), fixed.mean())
    assert math.isfinite(adaptive.mean())
