"""The fault catalogue of ``indiquad faults``: every fault as a change of the realistic
:class:`~indiquad.Plant` or of the reference, its plain-words description, and the references
flown (eq. (36), the blended far start, hover). The command that flies and tabulates them is
:mod:`indiquad.faults`, which re-exports these names."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._model import Features, FlatOutput
from .simulation import Disturbance, Plant, RotorFault
from .trajectories import Hover, Lissajous

__all__ = [
    "K_RAD_S",
    "SAFE_MAX_POS_ERR_M",
    "FULL",
    "BASELINE",
    "FAR_START_OFFSET_M",
    "FAR_START_YAW_RAD",
    "FAR_START_BLEND_S",
    "ROPE_FORCE_N",
    "ROPE_T0_S",
    "ROPE_T1_S",
    "DAMAGE_T0_S",
    "DAMAGE_MOTOR",
    "HOVER_DURATION_S",
    "UNSUPPORTED",
    "FAULTS",
    "PLAIN",
    "smoothstep9",
    "BlendedStart",
    "Hover",
    "Fault",
    "trajectory_of",
]

#: The speed parameter of eq. (36) flown by every fault flight [rad/s].
K_RAD_S = 0.9
#: Safety bound on the maximum position error ‖x − x_ref‖ over the flight [m].
SAFE_MAX_POS_ERR_M = 0.5

FULL = Features()
BASELINE = Features(linear_indi=False, angular_indi=False)

#: Far start: offset of the initial reference from eq. (36) (position [m], yaw [rad]) and the
#: time over which the offset is blended out [s].
FAR_START_OFFSET_M = (2.0, 0.0, 0.0)
FAR_START_YAW_RAD = math.radians(60.0)
FAR_START_BLEND_S = 1.25

#: Rope pull: a 5 N horizontal force along +x (inertial) for 2 s.
ROPE_FORCE_N = (5.0, 0.0, 0.0)
ROPE_T0_S = 5.0
ROPE_T1_S = 7.0
#: Propeller damage: onset [s] and the damaged motor (eq. (6) order).
DAMAGE_T0_S = 5.0
DAMAGE_MOTOR = 1
#: The hover flight of the rope pull lasts this long [s].
HOVER_DURATION_S = 10.0

#: Faults of the issue that the plant cannot express, with the reason (none left).
UNSUPPORTED: dict[str, str] = {}

# Coefficients of the degree-9 smoothstep s(u) = 126u⁵ − 420u⁶ + 540u⁷ − 315u⁸ + 70u⁹:
# s(0) = 0, s(1) = 1 and its derivatives 1..4 vanish at both ends.
_SMOOTHSTEP9 = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])


def smoothstep9(u: float) -> tuple[float, float, float, float, float]:
    """s(u) and its first four derivatives for u in [0, 1] (clamped outside)."""
    if u <= 0.0:
        return (0.0, 0.0, 0.0, 0.0, 0.0)
    if u >= 1.0:
        return (1.0, 0.0, 0.0, 0.0, 0.0)
    out = [float(_SMOOTHSTEP9(u))]
    p = _SMOOTHSTEP9
    for _ in range(4):
        p = p.deriv()
        out.append(float(p(u)))
    return (out[0], out[1], out[2], out[3], out[4])


class BlendedStart:
    """Eq. (36) with an initial offset that is blended out: the reference is
    ``σ(t) = σ₃₆(t) + (1 − s(t/T)) Δ`` with Δ = (position offset, yaw offset) and s the degree-9
    smoothstep. The blend is C⁴ at t = T (derivatives 1–4 of s vanish there) and its
    derivatives are exact.

    What it tests: :func:`indiquad.simulate` puts the vehicle on the reference at t = 0, so the
    flight starts *on* the offset reference with zero error. It tests tracking a large, smooth
    reference transient (2 m and 60° of yaw within T on top of eq. (36)): the extra
    acceleration, tilt, yaw rate and thrust it demands, and whether the saturation priority
    keeps the vehicle on it. It does not test recovery from an initial tracking error.
    """

    def __init__(
        self,
        base: Any,
        offset_m: Sequence[float] = FAR_START_OFFSET_M,
        yaw_offset_rad: float = FAR_START_YAW_RAD,
        blend_s: float = FAR_START_BLEND_S,
    ) -> None:
        self.base = base
        self.offset_m = np.asarray(offset_m, dtype=float)
        self.yaw_offset_rad = float(yaw_offset_rad)
        self.blend_s = float(blend_s)
        self.lap_time_s = getattr(base, "lap_time_s", None)

    def flat_output(self, t: float) -> FlatOutput:
        f = self.base.flat_output(t)
        tb = self.blend_s
        s = smoothstep9(t / tb)
        # w = 1 − s(t/T): w⁽ᵏ⁾ = −s⁽ᵏ⁾(t/T)/Tᵏ for k ≥ 1.
        w = (1.0 - s[0], -s[1] / tb, -s[2] / tb**2, -s[3] / tb**3, -s[4] / tb**4)
        d, dy = self.offset_m, self.yaw_offset_rad
        return FlatOutput(
            position=f.position + w[0] * d,
            velocity=f.velocity + w[1] * d,
            acceleration=f.acceleration + w[2] * d,
            jerk=f.jerk + w[3] * d,
            snap=f.snap + w[4] * d,
            yaw=f.yaw + w[0] * dy,
            yaw_rate=f.yaw_rate + w[1] * dy,
            yaw_acc=f.yaw_acc + w[2] * dy,
        )


@dataclass(frozen=True)
class Fault:
    """One row of the table: a name, how the plant changes, and which reference is flown."""

    name: str
    change: Callable[[Plant], Plant] | None
    trajectory: str = "lissajous"  # "lissajous", "far_start" or "hover"
    quick: bool = False  # part of the fast subset (tests/test_faults.py)
    blend_s: float = FAR_START_BLEND_S  # far start only: time to blend the offset out
    settle_s: float = 0.0  # metrics over t >= settle_s (initial-offset start only)


def _rope() -> tuple[Disturbance, ...]:
    return (Disturbance(ROPE_T0_S, ROPE_T1_S, np.array(ROPE_FORCE_N)),)


def _k_tau_motor1(p: Plant) -> Plant:
    k = np.array(p.k_tau_factors, dtype=float)
    k[0] *= 0.85
    return p.replace(k_tau_factors=k)


def _damage(loss: float) -> Callable[[Plant], Plant]:
    """Propeller damage: ``loss`` of thrust and torque of motor 1 from ``DAMAGE_T0_S`` on."""
    return lambda p: p.replace(rotor_faults=(RotorFault(DAMAGE_MOTOR, DAMAGE_T0_S, 1.0 - loss),))


FAULTS: tuple[Fault, ...] = (
    Fault("none (realistic plant)", lambda p: p, quick=True),
    Fault("steady wind 5 m/s (+x)", lambda p: p.replace(wind_mean_m_s=[5.0, 0.0, 0.0]), quick=True),
    Fault("gusts σ = (2, 2, 1) m/s", lambda p: p.replace(gust_sigma_m_s=[2.0, 2.0, 1.0])),
    Fault("drag plate C_D·A = 0.05 m²", lambda p: p.replace(drag_plate_cd_a_m2=0.05)),
    Fault("rope pull 5 N, 2 s, in flight", lambda p: p.replace(disturbances=_rope()), quick=True),
    Fault("rope pull 5 N, 2 s, in hover", lambda p: p.replace(disturbances=_rope()), "hover", quick=True),
    Fault("mass +30 %", lambda p: p.replace(mass_factor=1.30)),
    Fault("mass −20 %", lambda p: p.replace(mass_factor=0.80)),
    Fault("inertia +30 %", lambda p: p.replace(inertia_factors=[1.30, 1.30, 1.30])),
    Fault("inertia −30 %", lambda p: p.replace(inertia_factors=[0.70, 0.70, 0.70]), quick=True),
    Fault("k_τ −15 % on motor 1", _k_tau_motor1),
    Fault("rotor inertia J_rz ×2", lambda p: p.replace(j_rz_factor=2.0)),
    Fault("rotor inertia J_rz ×0.5", lambda p: p.replace(j_rz_factor=0.5)),
    Fault("rotor inertia J_rz ×3", lambda p: p.replace(j_rz_factor=3.0)),
    Fault("motor time constant τ_m ×1.5", lambda p: p.replace(motor_time_constant_factor=1.5)),
    Fault("propeller damage 30 % on motor 1 at t = 5 s", _damage(0.30)),
    Fault("propeller damage 50 % on motor 1 at t = 5 s", _damage(0.50)),
    Fault(
        "IMU noise ×3",
        lambda p: p.replace(
            gyro_noise_density_rad_s_sqrt_hz=3 * p.gyro_noise_density_rad_s_sqrt_hz,
            accel_noise_density_m_s2_sqrt_hz=3 * p.accel_noise_density_m_s2_sqrt_hz,
        ),
    ),
    Fault("accel bias σ = 0.5 m/s² (random)", lambda p: p.replace(accel_bias_sigma_m_s2=0.5)),
    Fault("gyro bias σ = 0.05 rad/s (random)", lambda p: p.replace(gyro_bias_sigma_rad_s=0.05)),
    Fault("IMU dropout 50 ms (at t = 5 s)", lambda p: p.replace(imu_dropout_start_s=5.0, imu_dropout_duration_s=0.050)),
    Fault("mocap latency +10 ms (28.5 ms, calibrated)", lambda p: p.replace(mocap_latency_s=p.mocap_latency_s + 0.010)),
    Fault("encoder noise ×5", lambda p: p.replace(encoder_edge_jitter_s=5 * p.encoder_edge_jitter_s)),
    Fault(
        "start 2 m + 60° yaw off the reference (metrics after 5 s)",
        lambda p: p.replace(initial_position_offset_m=[2.0, 0.0, 0.0], initial_yaw_offset_rad=math.radians(60.0)),
        quick=True,
        settle_s=5.0,
    ),
    Fault("far start (2 m, 60° yaw), 1.25 s blend", lambda p: p, "far_start", quick=True, blend_s=1.25),
    Fault("far start (2 m, 60° yaw), 1.0 s blend", lambda p: p, "far_start", blend_s=1.0),
)


#: Each fault row in plain words, with units (``indiquad faults --help``).
PLAIN: dict[str, str] = {
    "none (realistic plant)": "the realistic simulated plant unchanged: the reference row to compare the others with",
    "steady wind 5 m/s (+x)": "a constant 5 m/s wind blowing along +x",
    "gusts σ = (2, 2, 1) m/s": "random gusts with a standard deviation of 2, 2 and 1 m/s along x, y and z",
    "drag plate C_D·A = 0.05 m²": "an extra flat plate adds drag: drag area 0.05 m², about a 20 cm × 20 cm board",
    "rope pull 5 N, 2 s, in flight": "a rope pulls the vehicle with 5 N along +x from t = 5 s to t = 7 s of the trajectory",
    "rope pull 5 N, 2 s, in hover": "the same 5 N pull while the vehicle hovers at one point (a 10 s hover)",
    "mass +30 %": "the real vehicle is 30 % heavier than the controller's model",
    "mass −20 %": "the real vehicle is 20 % lighter than the controller's model",
    "inertia +30 %": "the real vehicle is 30 % harder to rotate (moments of inertia ×1.3) than the model",
    "inertia −30 %": "the real vehicle is 30 % easier to rotate (moments of inertia ×0.7) than the model",
    "k_τ −15 % on motor 1": "motor 1 gives 15 % less thrust at a given speed than the model says (thrust coefficient k_τ ×0.85)",
    "rotor inertia J_rz ×2": "the spinning rotors are twice as heavy to spin up and down as the model says",
    "rotor inertia J_rz ×0.5": "the spinning rotors are half as heavy to spin up and down as the model says",
    "rotor inertia J_rz ×3": "the spinning rotors are three times as heavy to spin up and down as the model says",
    "motor time constant τ_m ×1.5": "the motors reach a commanded speed 1.5× more slowly than the model says",
    "propeller damage 30 % on motor 1 at t = 5 s": "at t = 5 s, motor 1's propeller loses 30 % of its thrust and torque",
    "propeller damage 50 % on motor 1 at t = 5 s": "at t = 5 s, motor 1's propeller loses 50 % of its thrust and torque",
    "IMU noise ×3": "the accelerometer and gyroscope are three times noisier than by default",
    "accel bias σ = 0.5 m/s² (random)": "the accelerometer reads a constant random offset, about 0.5 m/s² per axis, drawn per seed",
    "gyro bias σ = 0.05 rad/s (random)": "the gyroscope reads a constant random offset, about 0.05 rad/s (3 °/s) per axis, drawn per seed",
    "IMU dropout 50 ms (at t = 5 s)": "the IMU sends no new samples for 50 ms from t = 5 s; the controller keeps using the last one",
    "mocap latency +10 ms (28.5 ms, calibrated)": "motion-capture data arrive 10 ms later than by default; the "
                                                  "controller is told the new delay (28.5 ms in all)",
    "encoder noise ×5": "the motor-speed sensors' timing jitter is five times the default (10 µs instead of 2 µs)",
    "start 2 m + 60° yaw off the reference (metrics after 5 s)": "the vehicle starts 2 m and 60° of heading away from where the "
                                                                 "trajectory begins; errors are counted from t = 5 s",
    "far start (2 m, 60° yaw), 1.25 s blend": "the trajectory itself starts 2 m and 60° of heading away and slides onto eq. (36) "
                                              "within 1.25 s (a demanding but smooth reference, flown from zero error)",
    "far start (2 m, 60° yaw), 1.0 s blend": "the same slide within 1.0 s: refused before flight, because it needs more "
                                             "turning moment than the rotors give",
}


def trajectory_of(kind: str, blend_s: float = FAR_START_BLEND_S) -> Any:
    """The reference of a :class:`Fault`'s ``trajectory`` kind."""
    base = Lissajous(K_RAD_S)
    if kind == "lissajous":
        return base
    if kind == "far_start":
        return BlendedStart(base, blend_s=blend_s)
    if kind == "hover":
        return Hover()
    raise ValueError(f"unknown trajectory kind {kind!r}")
