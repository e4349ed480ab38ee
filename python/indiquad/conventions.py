"""Convention checks: warnings for the sensor and frame mistakes that fly (badly) without an
error, checked by :class:`indiquad.Controller` on its own inputs and outputs.

A plant or flight computer that hands the controller a kinematic acceleration instead of the
specific force, a flipped accelerometer, a transposed rotation, RPM instead of rad/s, or
motors in another order than eq. (6)'s gets no error: every value is finite and in range.
The controller then flies poorly or diverges within about a second. These checks look at
0.1 s windows, sampled at about 100 Hz, and warn once per kind with the likely mistake and
its fix (:class:`ConventionWarning`). They never change a command.

Each check compares two things that must agree whatever the trajectory:

- accelerometer: its body-z specific force against the specific thrust the measured motor
  speeds produce, −k_τ Σ ω² / m (both ≈ −g at hover, negative upward; not the command, which
  INDI itself bends around a wrong accelerometer); a ratio below −0.5 means a flipped sign,
  a ratio of magnitude below 0.5 a kinematic acceleration (skipped when the speeds look like
  RPM);
- rotation: the change of the measured rotation over a window against the gyro integrated
  over it (R_startᵀ R_end ≈ exp([Σ Ω dt]×) for body rates, first order); a mismatch above
  half the rotation, twice in a row, means a transposed matrix or a gyro in another frame;
- motor speeds: a mean above 1.5 ω_max looks like RPM;
- INDI estimates: an external force above the weight or an external moment above half the
  vehicle's roll/pitch authority, held over a window, means a model or wiring mistake (motor
  order, spin directions, mass, units).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from ._model import STANDARD_GRAVITY_M_S2, Quadrotor


class ConventionWarning(UserWarning):
    """The controller's inputs look like a convention mistake (see :mod:`indiquad.conventions`)."""


#: Samples per window (at the check rate of about 100 Hz: 0.1 s).
WINDOW = 10

MESSAGES = {
    "accel_sign": (
        "accelerometer sign looks flipped: its body-z specific force is opposite to the commanded "
        "thrust. It must read the specific force Rᵀ(a − g i_z), [0, 0, −g] at hover (body z down, FRD)."
    ),
    "accel_kinematic": (
        "accelerometer looks like a kinematic acceleration (≈ 0 at hover): give the specific force "
        "an accelerometer reads, Rᵀ(a − g i_z), [0, 0, −g] at hover."
    ),
    "rotation": (
        "measured attitude does not turn with the gyro: the rotation looks transposed (it must map "
        "body to inertial, columns b_x b_y b_z; from a quaternion give order='wxyz' or 'xyzw' "
        "explicitly) or the gyro is not in the body frame (FRD, rad/s)."
    ),
    "rpm": "motor speeds look like RPM: give rad/s (RPM × 2π/60).",
    "force": (
        "INDI external-force estimate above the weight for 0.1 s: check the mass, the "
        "accelerometer units (m/s², not g) and the motor speeds (rad/s, eq. (6) order)."
    ),
    "moment": (
        "INDI external-moment estimate above half the roll/pitch authority for 0.1 s: check the "
        "motor order (eq. (6): 1 front-left, 2 front-right, 3 rear-right, 4 rear-left; not PX4's "
        "1 front-right, 2 rear-left, 3 front-left, 4 rear-right) and the spin directions (1, 3 "
        "clockwise seen from above)."
    ),
}


def _vee_log(r: np.ndarray) -> np.ndarray:
    """Rotation vector of a rotation matrix (axis × angle)."""
    c = max(-1.0, min(1.0, (float(np.trace(r)) - 1.0) / 2.0))
    angle = math.acos(c)
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    s = math.sin(angle)
    return v * (0.5 if s < 1e-9 else angle / (2.0 * s))


class ConventionChecker:
    """The checks of this module for one vehicle; feed it with :meth:`update` about 100 times
    per second. :attr:`fired` holds the kinds that warned (each warns once)."""

    def __init__(self, quad: Quadrotor, gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> None:
        self.mass_kg = quad.mass_kg
        self.k_tau = quad.k_tau
        self.weight_n = quad.mass_kg * gravity_m_s2
        self.omega_max = quad.omega_max_rad_s
        g1 = quad.g1()
        self.moment_max_nm = 0.5 * float(np.sum(np.abs(g1[0]))) * quad.omega_max_rad_s**2
        # The weight itself: aerodynamic drag in an aggressive maneuver reaches half of it
        # (RotorPy's hummingbird in a barrel roll), a wrong model or wiring more.
        self._force_limit2 = self.weight_n**2  # on |f_ext|²
        self._moment_limit = 0.5 * self.moment_max_nm
        self._rpm_limit = 1.5 * self.omega_max
        self.fired: set[str] = set()
        self._r_start: np.ndarray | None = None
        self._reset_window()
        self._rot_bad = 0

    def _reset_window(self) -> None:
        self._n = 0
        self._acc_z = self._tau = 0.0
        self._force = self._moment = self._rpm = 0
        self._turned = [0.0, 0.0, 0.0]

    def _warn(self, kind: str) -> None:
        if kind not in self.fired:
            self.fired.add(kind)
            # _warn ← _judge ← update ← Controller._check ← Controller.step ← the caller
            warnings.warn(MESSAGES[kind], ConventionWarning, stacklevel=6)

    def update(self, dt_s: float, rotation: Any, gyro: Any, accel: Any, motor_speeds: Any, out: Any) -> None:
        """One sample: the inputs of a step, the time since the previous sample ``dt_s`` and the
        step's output (``f_ext_est``, ``mu_ext_est``). Non-finite samples are
        skipped (the controller screens them). Kept cheap (a few µs): the gyro is integrated
        to first order (a sum; the window's rotations are small), sums and counts only."""
        wx, wy, wz = (float(x) for x in gyro)
        az = float(accel[2])
        m0, m1, m2, m3 = (float(x) for x in motor_speeds)
        speed = (m0 + m1 + m2 + m3) / 4.0
        if not math.isfinite(wx + wy + wz + az + speed):
            return
        if self._r_start is None:
            self._r_start = np.asarray(rotation, dtype=float)
        else:
            t = self._turned
            t[0] += wx * dt_s
            t[1] += wy * dt_s
            t[2] += wz * dt_s
        self._n += 1
        self._acc_z += az
        self._tau -= self.k_tau * (m0 * m0 + m1 * m1 + m2 * m2 + m3 * m3) / self.mass_kg
        f = out.f_ext_est
        self._force += int(f[0] * f[0] + f[1] * f[1] + f[2] * f[2] > self._force_limit2)
        mu = out.mu_ext_est
        self._moment += int(max(abs(mu[0]), abs(mu[1])) > self._moment_limit)
        self._rpm += int(speed > self._rpm_limit)  # the mean speed
        if self._n >= WINDOW:
            r = np.asarray(rotation, dtype=float)
            if np.isfinite(r).all():
                self._judge(r)
                self._r_start = r
            self._reset_window()

    def _judge(self, r_end: np.ndarray) -> None:
        n = self._n
        ratio = self._acc_z / self._tau if abs(self._tau) > 1e-9 else 1.0
        if self._rpm > n // 2:
            self._warn("rpm")
        elif ratio < -0.5:
            self._warn("accel_sign")
        elif abs(ratio) < 0.5:
            self._warn("accel_kinematic")
        if self._force == n:
            self._warn("force")
        if self._moment == n:
            self._warn("moment")
        assert self._r_start is not None
        turned = np.array(self._turned)
        angle = float(np.linalg.norm(turned))
        if angle > 0.05:
            seen = _vee_log(self._r_start.T @ r_end)
            self._rot_bad = self._rot_bad + 1 if float(np.linalg.norm(seen - turned)) > 0.5 * angle else 0
            if self._rot_bad >= 2:
                self._warn("rotation")
