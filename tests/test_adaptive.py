"""Adaptive INDI (issue 14, ``ControllerOptions.adapt_effectiveness``): off by default and then
inert; on, it beats the fixed model after propeller damage (held-out seeds)."""

from __future__ import annotations

import numpy as np
import pytest

import indiquad as iq
from indiquad.errors import ArgumentTypeError

ADAPT = iq.ControllerOptions(adapt_effectiveness=True)
TRAJ = iq.trajectories.Lissajous(0.9)
#: The issue's damage case: 30 % on motor 1 at t = 5 s.
DAMAGE = (iq.RotorFault(1, 5.0, 0.7),)


def _rms_cm(f: iq.Flight) -> float:
    return float(np.sqrt(np.mean(np.sum(f.position_error_m**2, axis=1)))) * 100


def test_option_is_off_by_default_and_typed() -> None:
    assert iq.ControllerOptions().adapt_effectiveness is False
    with pytest.raises(ArgumentTypeError) as e:
        iq.ControllerOptions(adapt_effectiveness=1)
    assert e.value.param == "adapt_effectiveness"


def test_off_logs_nominal_estimates_and_on_learns_within_bounds() -> None:
    plant = iq.Plant.default().replace(rotor_faults=DAMAGE)
    off = iq.simulate(TRAJ, plant=plant, seed=0, duration_s=8.0)
    assert np.all(off.effectiveness_est == 1.0) and np.all(off.torque_effectiveness_est == 1.0)
    on = iq.simulate(TRAJ, plant=plant, seed=0, duration_s=8.0, controller_options=ADAPT)
    est = np.hstack([on.effectiveness_est, on.torque_effectiveness_est])
    assert np.all((est >= 0.25) & (est <= 2.0))
    settle = on.time_s < 0.5  # the estimator waits for the filters to settle
    assert np.all(est[settle] == 1.0) and np.any(est[~settle] != 1.0)
    assert np.all(on.j_rz_scale_est == 1.0)  # J_rz is not estimated


def test_adaptive_beats_the_fixed_model_after_propeller_damage() -> None:
    # Issue 14 target on held-out seeds 0-4: damaged adaptive lap below the damaged fixed-model
    # lap and within 1.2x the undamaged (fixed-model) lap, in the mean over seeds.
    damaged = iq.Plant.default().replace(rotor_faults=DAMAGE)
    fixed, adaptive, intact = [], [], []
    for s in range(5):
        fixed.append(_rms_cm(iq.simulate(TRAJ, plant=damaged, seed=s)))
        adaptive.append(_rms_cm(iq.simulate(TRAJ, plant=damaged, seed=s, controller_options=ADAPT)))
        intact.append(_rms_cm(iq.simulate(TRAJ, seed=s)))
    assert np.mean(adaptive) < np.mean(fixed), (adaptive, fixed)
    assert np.mean(adaptive) <= 1.2 * np.mean(intact), (adaptive, intact)
