"""Fly indiquad's controller around your own plant: a plain numpy rigid body, no indiquad
simulator involved.

    python examples/own_plant.py [k]

What a plant written around :class:`indiquad.Controller` must honour (all in indiquad's
frame: inertial z down, gravity +g i_z, body FRD, rotation body → inertial, motors in eq. (6)
order 1 front-left, 2 front-right, 3 rear-right, 4 rear-left):

- the ESC contract: the controller's PWM ζ drives each motor towards ``quad.speed_of_pwm(ζ)``
  (eq. (35)'s p inverted; × V/V_nom at another battery voltage) with time constant τ_m;
- the accelerometer reads the specific force Rᵀ(a − g i_z) (hover: [0, 0, −g]), not the
  kinematic acceleration; the gyro reads body rates in rad/s; the encoders rad/s, not RPM;
- the flight starts on the reference: :func:`indiquad.reference_state` gives the attitude,
  body rates and motor speeds there, in the attitude law's own definition.

Prints the RMS and maximum position error of one lap of eq. (36) at speed factor k
(default 0.9), ideal sensors at the control rate.
"""

from __future__ import annotations

import sys

import numpy as np

import indiquad as iq

G = iq.STANDARD_GRAVITY_M_S2


def skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotate(r: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """R · exp([θ]×) (Rodrigues), so that R stays a rotation."""
    a = float(np.linalg.norm(theta))
    if a < 1e-12:
        return r
    k = skew(theta / a)
    return r @ (np.eye(3) + np.sin(a) * k + (1.0 - np.cos(a)) * (k @ k))


class RigidBodyPlant:
    """Rigid body with first-order motors (eq. (5): [μ; T] = G1 ω°² + G2 ω̇), semi-implicit
    Euler at ``dt_s``."""

    def __init__(self, quad: iq.Quadrotor, start: iq.ReferenceState, dt_s: float) -> None:
        self.quad, self.dt = quad, dt_s
        self.g1, self.g2 = quad.g1(), quad.g2()
        self.j = quad.inertia_kg_m2
        self.j_inv = np.linalg.inv(self.j)
        self.x, self.v = start.position.copy(), start.velocity.copy()
        self.r, self.w = start.rotation.copy(), start.body_rates.copy()
        self.omega = start.motor_speeds.copy()
        self.accel = np.array([0.0, 0.0, G])
        self.specific_force = start.specific_force.copy()

    def step(self, pwm: np.ndarray) -> None:
        target = self.quad.speed_of_pwm(pwm)  # the ESC contract
        omega_dot = (target - self.omega) / self.quad.motor_time_constant_s
        wrench = self.g1 @ self.omega**2 + self.g2 @ omega_dot
        moment, thrust = wrench[:3], wrench[3]  # thrust < 0: along −b_z
        f_body = np.array([0.0, 0.0, thrust / self.quad.mass_kg])  # specific force, body
        self.accel = self.r @ f_body + np.array([0.0, 0.0, G])
        w_dot = self.j_inv @ (moment - np.cross(self.w, self.j @ self.w))
        self.omega = self.omega + omega_dot * self.dt
        self.v = self.v + self.accel * self.dt
        self.x = self.x + self.v * self.dt
        self.w = self.w + w_dot * self.dt
        self.r = rotate(self.r, self.w * self.dt)
        self.specific_force = f_body

    def measurement(self) -> iq.Measurement:
        """Ideal sensors: mocap position/velocity/attitude, gyro, accelerometer, encoders."""
        return iq.Measurement(self.x, self.v, self.r, self.w, self.specific_force, self.omega)


def fly(k: float = 0.9, rate_hz: float = 500.0, substeps: int = 8, duration_s: float | None = None) -> tuple[float, float]:
    """Eq. (36) for ``duration_s`` (default one lap), the plant stepping ``substeps`` times per
    control period (first-order integration: the error converges as the substeps grow);
    returns (RMS, max) position error [m]."""
    quad = iq.Quadrotor.default()
    traj = iq.trajectories.Lissajous(k=k)
    ctrl = iq.Controller(quad, rate_hz=rate_hz)
    plant = RigidBodyPlant(quad, iq.reference_state(traj, 0.0, quad), 1.0 / (rate_hz * substeps))
    n = int(round((traj.lap_time_s if duration_s is None else duration_s) * rate_hz))
    err = np.empty(n)
    for i in range(n):
        t = i / rate_hz
        ref = traj.flat_output(t)
        err[i] = np.linalg.norm(plant.x - ref.position)
        out = ctrl.step(plant.measurement(), ref)
        for _ in range(substeps):
            plant.step(out.pwm)
    return float(np.sqrt(np.mean(err**2))), float(err.max())


if __name__ == "__main__":
    k = float(sys.argv[1]) if len(sys.argv) > 1 else 0.9
    rms, worst = fly(k)
    print(f"own numpy plant, eq. (36) at k = {k}: RMS {100 * rms:.3f} cm, max {100 * worst:.3f} cm")
