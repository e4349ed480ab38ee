"""Measures every target of issue 14 (adaptive INDI) over held-out seeds and prints markdown.

    .venv/bin/python scripts/adaptive_eval.py [--seeds 10-29] [--bias-seeds 10-109] [--workers 1]

The estimator's settings were chosen looking at seeds 0-2 only; the default seeds here are
10-29 (statistics) and 10-109 (the issue's "over 100 seeds"). Every figure is mean ± sd over
those seeds. Two plants:

* ``default``: ``Plant.default()``, whose true vehicle differs from the controller's model
  (mass ×1.03, J ×1.08/1.06/1.05, k_τ ×0.97/1.02/1/0.98, k_μz ×1.1/1.05/1.08/0.95, J_rz ×1.2,
  τ_m ×1.1). The physical truth of η_i is k_τ,i,true / k_τ,i,model (× the damage), but the
  thrust row also sees m_model/m_true and the roll/pitch rows J_model/J_true, which the
  estimator does not separate: the default-plant errors mix the two.
* ``matched``: the same plant (sensors, timing, aerodynamics, battery, gusts) with the true
  mass, inertia, k_τ and k_μz equal to the model's, so that the truth is exactly the damage
  (1 on intact rotors); ``matched, 500 Hz IMU`` the same with the IMU sampled at 500 Hz instead
  of 100 Hz (rotor vibration then no longer aliases into the filter band).

The estimator ties ζ_i to η_i (the "8 scales" are then η twice).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import indiquad as iq
from indiquad import paper
from indiquad.errors import FlightDivergedError
from indiquad.trajectories import Hover

ADAPT = iq.ControllerOptions(adapt_effectiveness=True)
FIXED = iq.ControllerOptions()
K = 0.9
T_DAMAGE_S = 5.0
DAMAGE = 0.7
#: True-vehicle fields set to the model for the matched plant.
MATCHED = dict(mass_factor=1.0, inertia_factors=[1.0, 1.0, 1.0], k_tau_factors=[1.0] * 4, k_mu_z_factors=[1.0] * 4)
#: Constant external moment of the bias target [N·m] (body frame, the whole flight).
MOMENT_NM = (0.02, 0.0, 0.01)
SETTLE_S = 0.5


def seeds(spec: str) -> list[int]:
    a, b = spec.split("-")
    return list(range(int(a), int(b) + 1))


def ms(x: list[float] | np.ndarray, fmt: str = ".3f") -> str:
    x = np.asarray(x, dtype=float)
    return f"{np.mean(x):{fmt}} ± {np.std(x, ddof=1) if len(x) > 1 else 0.0:{fmt}}"


def fly(scen: list[dict], workers: int) -> list:
    return iq.simulate_many(scen, workers=workers, return_exceptions=True)


def rms_cm(f) -> float:
    return 100.0 * f.metrics.rms_pos_err_m


def est(f) -> np.ndarray:
    """(n, 8): η̂ then ζ̂ per step."""
    return np.hstack([f.effectiveness_est, f.torque_effectiveness_est])


def at(f, t: float) -> np.ndarray:
    return est(f)[np.searchsorted(f.time_s, t)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="10-29")
    ap.add_argument("--bias-seeds", default="10-109")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--hover-s", type=float, default=60.0)
    a = ap.parse_args()
    S, B, W = seeds(a.seeds), seeds(a.bias_seeds), a.workers
    t0 = time.time()
    default = iq.Plant.default()
    matched = default.replace(**MATCHED)
    fault = (iq.RotorFault(1, T_DAMAGE_S, DAMAGE),)
    traj = iq.trajectories.Lissajous(K)
    truth_default = np.hstack([default.k_tau_factors, default.k_mu_z_factors])
    print(f"# Issue 14 targets, seeds {a.seeds} (bias: {a.bias_seeds}), mean ± sd\n")

    # 1. Damage: estimate 0.5 s after the onset; RMS fixed / adaptive / undamaged.
    print("## 30 % damage on motor 1 at t = 5 s, k = 0.9\n")
    print("| plant | truth η₁ | rel. error η̂₁ at 5.5 s [%] | seeds within 5 % | rel. error ζ̂₁ at 5.5 s [%] | mean rel. error η̂₁ over 5.5 s–end [%] |")
    print("|---|---|---|---|---|---|")
    fast = matched.replace(imu_rate_hz=500.0)
    for name, plant, tr in (("matched", matched, np.ones(8)), ("matched, 500 Hz IMU", fast, np.ones(8)), ("default", default, truth_default)):
        tr = tr.copy()
        tr[0] *= DAMAGE
        tr[4] *= DAMAGE
        fl = fly([dict(trajectory=traj, plant=plant.replace(rotor_faults=fault), seed=s, controller_options=ADAPT) for s in S], W)
        ok = [f for f in fl if not isinstance(f, BaseException)]
        e1 = [100 * abs(at(f, T_DAMAGE_S + 0.5)[0] - tr[0]) / tr[0] for f in ok]
        z1 = [100 * abs(at(f, T_DAMAGE_S + 0.5)[4] - tr[4]) / tr[4] for f in ok]
        after = [100 * np.mean(np.abs(est(f)[f.time_s >= T_DAMAGE_S + 0.5, 0] - tr[0]) / tr[0]) for f in ok]
        print(f"| {name} | {tr[0]:.3f} | {ms(e1, '.1f')} | {sum(e < 5 for e in e1)}/{len(ok)} | {ms(z1, '.1f')} | {ms(after, '.1f')} |")
    print()
    rows = {}
    for label, plant, opts in (
        ("undamaged, fixed", default, FIXED),
        ("undamaged, adaptive", default, ADAPT),
        ("damaged, fixed", default.replace(rotor_faults=fault), FIXED),
        ("damaged, adaptive", default.replace(rotor_faults=fault), ADAPT),
    ):
        fl = fly([dict(trajectory=traj, plant=plant, seed=s, controller_options=opts) for s in S], W)
        rows[label] = [rms_cm(f) if not isinstance(f, BaseException) else math.inf for f in fl]
    print("| default plant, k = 0.9 | RMS ‖x − x_ref‖ [cm] |")
    print("|---|---|")
    for label, r in rows.items():
        print(f"| {label} | {ms(r)} |")
    ratio = np.array(rows["damaged, adaptive"]) / np.array(rows["undamaged, fixed"])
    diff = np.array(rows["damaged, adaptive"]) - np.array(rows["damaged, fixed"])
    print(f"\ndamaged adaptive / undamaged fixed (paired): {ms(ratio)} (target ≤ 1.2); "
          f"damaged adaptive − damaged fixed: {ms(diff)} cm, adaptive lower on {int(np.sum(diff < 0))}/{len(S)} seeds\n")

    # 2. Hover without excitation.
    print(f"## Hover {a.hover_s:g} s: max over the flight of |θ̂ − 1| over the 8 scales [%]\n")
    print("| plant | max drift [%] | seeds ≤ 1 % |")
    print("|---|---|---|")
    for name, plant in (("matched", matched), ("matched, 500 Hz IMU", fast), ("default", default)):
        d = []
        for s in S:
            f = iq.simulate(Hover(), plant=plant, seed=s, duration_s=a.hover_s, controller_options=ADAPT)
            d.append(100 * np.max(np.abs(est(f) - 1.0)))
        print(f"| {name} | {ms(d, '.2f')} | {sum(x <= 1.0 for x in d)}/{len(S)} |")
    print()

    # 3. Constant external moment: bias of the estimates against the same seed without it.
    print(f"## Constant external moment {MOMENT_NM} N·m (whole lap, k = 0.9, matched plant)\n")
    dist = (iq.Disturbance(0.0, 1e9, (0.0, 0.0, 0.0), MOMENT_NM),)
    with_m = fly([dict(trajectory=traj, plant=matched.replace(disturbances=dist), seed=s, controller_options=ADAPT) for s in S], W)
    without = fly([dict(trajectory=traj, plant=matched, seed=s, controller_options=ADAPT) for s in S], W)
    fixed_m = fly([dict(trajectory=traj, plant=matched.replace(disturbances=dist), seed=s, controller_options=FIXED) for s in S], W)
    late = lambda f: est(f)[f.time_s >= 2.0].mean(axis=0)  # noqa: E731
    bias = [100 * np.max(np.abs(late(f) - late(g))) for f, g in zip(with_m, without)]
    abs_bias = [100 * np.max(np.abs(late(f) - 1.0)) for f in with_m]
    print(f"- max over the 8 scales of |mean θ̂ (t ≥ 2 s) with − without| : {ms(bias, '.2f')} % (target ≤ 2 %), "
          f"≤ 2 % on {sum(b <= 2 for b in bias)}/{len(S)} seeds")
    print(f"- the same against the truth 1 (with the moment): {ms(abs_bias, '.2f')} %")
    print(f"- RMS with the moment: adaptive {ms([rms_cm(f) for f in with_m])} cm, fixed {ms([rms_cm(f) for f in fixed_m])} cm; "
          f"without: adaptive {ms([rms_cm(f) for f in without])} cm\n")

    # 4. Bias over many seeds (matched plant: truth 1; and damaged: truth 0.7 on rotor 1).
    print(f"## Bias over seeds {a.bias_seeds} (matched plant, k = 0.9; mean over t ≥ 2 s, or t ≥ 6 s after damage)\n")
    print("| case | " + " | ".join(f"η{i}" for i in range(1, 5)) + " | " + " | ".join(f"ζ{i}" for i in range(1, 5)) + " |")
    print("|---|" + "---|" * 8)
    for name, plant, tr, t_from in (
        ("intact, bias [%]", matched, np.ones(8), 2.0),
        ("30 % damage on 1, bias [%]", matched.replace(rotor_faults=fault), np.array([DAMAGE, 1, 1, 1, DAMAGE, 1, 1, 1]), 6.0),
    ):
        fl = fly([dict(trajectory=traj, plant=plant, seed=s, controller_options=ADAPT) for s in B], W)
        b = np.array([100 * (est(f)[f.time_s >= t_from].mean(axis=0) - tr) / tr for f in fl if not isinstance(f, BaseException)])
        print(f"| {name} | " + " | ".join(ms(b[:, i], ".2f") for i in range(8)) + " |")
    print()

    # 5. τ_m sweep, every Table II column.
    print("## True τ_m / model, every Table II column: diverged flights (max error ≥ 25 cm or stopped) and RMS [cm]\n")
    cols = paper.TABLE_II
    print("| τ_m factor | " + " | ".join(f"k={c.k_rad_s:g}, ψ̇={c.yaw_rate_rad_s:.2f} fixed | adaptive" for c in cols) + " |")
    print("|---|" + "---|---|" * len(cols))
    for tf in (0.5, 0.75, 1.0, 1.5, 2.0):
        cells = []
        for c in cols:
            for opts in (FIXED, ADAPT):
                fl = fly([dict(trajectory=iq.trajectories.Lissajous(c.k_rad_s, c.yaw_rate_rad_s),
                               plant=default.replace(motor_time_constant_factor=tf), seed=s, controller_options=opts) for s in S], W)
                div = sum(isinstance(f, BaseException) or f.metrics.max_pos_err_m >= 0.25 for f in fl)
                ok = [rms_cm(f) for f in fl if not isinstance(f, BaseException) and f.metrics.max_pos_err_m < 0.25]
                cells.append(f"{div}/{len(S)} div, {ms(ok, '.2f') if ok else '–'}")
        print(f"| {tf:g} | " + " | ".join(cells) + " |")
    print()

    # 6. Table II, fixed against adaptive.
    print("## Table II, default plant, fixed | adaptive (paired difference adaptive − fixed)\n")
    names = ("rms_pos_err_m", "max_pos_err_m", "rms_yaw_err_deg", "max_yaw_err_deg")
    scale = (100, 100, 1, 1)
    print("| row | " + " | ".join(f"k={c.k_rad_s:g}, ψ̇={c.yaw_rate_rad_s:.2f}" for c in cols) + " |")
    print("|---|" + "---|" * len(cols))
    res = {}
    for c in cols:
        for key, opts in (("f", FIXED), ("a", ADAPT)):
            res[(c, key)] = fly([dict(trajectory=iq.trajectories.Lissajous(c.k_rad_s, c.yaw_rate_rad_s), plant=default, seed=s,
                                      duration_s=6 * math.pi / c.k_rad_s, controller_options=opts) for s in S], W)
    for n, sc in zip(names, scale):
        cells = []
        for c in cols:
            fv = np.array([sc * getattr(f.metrics, n) for f in res[(c, "f")]])
            av = np.array([sc * getattr(f.metrics, n) for f in res[(c, "a")]])
            cells.append(f"{ms(fv, '.2f')} \\| {ms(av, '.2f')} ({ms(av - fv, '+.2f')}, adaptive better {int(np.sum(av < fv))}/{len(S)})")
        print(f"| {n} | " + " | ".join(cells) + " |")
    print(f"\n({time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()
