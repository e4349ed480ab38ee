"""Can the motor time constant τ_m be estimated from what the controller sees? An offline check.

Flies eq. (36) in the realistic plant with the true τ_m scaled by ``--factor`` and estimates each
motor's τ_m from the flight log, over the lap after the first second, from exactly the signals
the controller has:

- the motor speeds as the encoders report them (``meas_motor_speed_rad_s``: quantised, delayed);
- its own PWM command one step earlier, turned into the commanded steady-state speed by the ESC
  contract it assumes (``Quadrotor.speed_of_pwm`` at the nominal voltage);
- both passed through the controller's own Butterworth-2 with derivative output
  (``indiquad.Butterworth2``), so that for a first-order motor ``ω̇_f = (u_f − ω_f)/τ_m``.

Two batch least-squares estimators of that line, per motor (x = u_f − ω_f, y = ω̇_f):

- ``forward``: y on x, ``1/τ = Σxy / Σx²``. The encoder's quantisation noise in ω_f enters Σx²
  and biases τ upwards (the errors-in-variables bias);
- ``reverse``: x on y, ``τ = Σxy / Σy²``. The same noise cancels in Σxy (a stationary signal is
  uncorrelated with its own derivative), so only the noise in ω̇_f remains, small against the
  derivative's excursions in aggressive flight.

The method was chosen on the tuning seeds 0–1 (and the effects switched off one at a time on
seed 0); the default seeds 10–19 are held out. This is an offline, whole-lap estimate, not the
online estimator issue 14 asks for; it shows what one built on the reverse regression could
reach. Run: ``python scripts/tau_m_feasibility.py [--factor 1.5] [--seeds 10-19] [--k 0.9]``.
"""

from __future__ import annotations

import argparse

import numpy as np

import indiquad as iq

RATE_HZ = 500.0
#: Samples left out at the start: the filters' transient and the take-off from the reference.
SKIP_S = 1.0


def filtered(signal: np.ndarray, cutoff_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Each column of ``signal`` through the controller's Butterworth-2: (value, derivative)."""
    out = np.empty((2, *signal.shape))
    for j in range(signal.shape[1]):
        f = iq.Butterworth2(cutoff_rad_s, RATE_HZ)
        for i, u in enumerate(signal[:, j]):
            out[:, i, j] = f.step(float(u))
    return out[0], out[1]


def estimates(flight: iq.Flight, quad: iq.Quadrotor, cutoff_rad_s: float) -> dict[str, np.ndarray]:
    """Per-motor τ_m [s] of the two estimators (module docstring) from one flight."""
    u = quad.speed_of_pwm(flight.cmd_pwm)
    u = np.vstack([u[:1], u[:-1]])  # the PWM of the previous step is the one being applied
    w_f, w_dot_f = filtered(flight.meas_motor_speed_rad_s, cutoff_rad_s)
    u_f, _ = filtered(u, cutoff_rad_s)
    sl = slice(int(SKIP_S * RATE_HZ), None)
    x, y = (u_f - w_f)[sl], w_dot_f[sl]
    sxy, sxx, syy = (x * y).sum(0), (x * x).sum(0), (y * y).sum(0)
    return {"forward": sxx / sxy, "reverse": sxy / syy}


def seed_range(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--factor", type=float, default=1.5, help="true τ_m over the model's (default 1.5)")
    ap.add_argument("--seeds", type=seed_range, default=seed_range("10-19"),
                    help="seeds a-b (default the held-out 10-19)")
    ap.add_argument("--k", type=float, default=0.9, help="speed parameter of eq. (36) [rad/s] (default 0.9)")
    a = ap.parse_args()
    quad = iq.Quadrotor.default()
    cutoff = iq.ControllerOptions().filter_cutoff_rad_s
    true_tau = quad.motor_time_constant_s * a.factor
    plant = iq.Plant.default().replace(motor_time_constant_factor=a.factor)
    rel: dict[str, list[np.ndarray]] = {"forward": [], "reverse": []}
    for s in a.seeds:
        f = iq.simulate(iq.trajectories.Lissajous(a.k), quad=quad, plant=plant, seed=s)
        for name, tau in estimates(f, quad, cutoff).items():
            rel[name].append(tau / true_tau - 1.0)
    print(f"τ_m × {a.factor:g} (true {true_tau * 1e3:.1f} ms), k = {a.k:g} rad/s, seeds {a.seeds[0]}–{a.seeds[-1]}, "
          "realistic plant: relative error of the per-motor estimate [%]")
    for name, e in rel.items():
        v = np.concatenate(e) * 100.0
        print(f"  {name:8s} mean {v.mean():+6.1f}  sd {v.std(ddof=1):4.1f}  max |e| {np.abs(v).max():5.1f}  "
              f"within 10 %: {int(np.sum(np.abs(v) <= 10.0))}/{v.size}")


if __name__ == "__main__":
    main()
