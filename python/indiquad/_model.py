"""Vehicle parameters, gains, feature switches, reference and measurement types.

All values are SI: m, s, rad, kg, N, N·m, rad/s. Frames follow the paper: inertial z down
(gravity +g i_z), body FRD, ZYX Euler angles, specific thrust negative upward. Motor order is
that of eq. (6): 1 front-left, 2 front-right, 3 rear-right, 4 rear-left (1, 3 clockwise seen
from above).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core
from ._arrays import as_array, as_float, error
from ._rotation import rotation as _rotation_of
from .errors import NonPositiveParameterError, NotOrthonormalError, OutOfRangeError, ParameterError

STANDARD_GRAVITY_M_S2: float = _core.STANDARD_GRAVITY_M_S2

# The defaults below are the Rust core's, read from the native module (one source; tests/
# test_defaults.py checks every one against it).
_QUAD_DEFAULTS: dict[str, Any] = _core.default_quadrotor()
_FEATURE_DEFAULTS: dict[str, bool] = _core.controller_defaults()["features"]
_DESIGN_DEFAULTS: dict[str, float] = _core.function_defaults()["design_poles"]

#: Names of the vehicle presets of :meth:`Quadrotor.preset` (each a classmethod of that name).
VEHICLE_PRESETS = ("default", "racer")


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True, eq=False)
class Quadrotor:
    """Vehicle parameters (validated by the Rust core on construction).

    Attributes:
        mass_kg: vehicle mass m [kg].
        inertia_kg_m2: full inertia tensor J [kg·m²], (3, 3), symmetric positive definite.
        l_x_m, l_y_m: moment arms of Fig. 1 [m].
        k_tau: rotor thrust coefficient k_τ [N/(rad/s)²].
        k_mu_z: rotor drag-torque coefficient k_μz [N·m/(rad/s)²].
        j_rz_kg_m2: rotor + propeller inertia J_rz [kg·m²] (eq. 7).
        omega_min_rad_s, omega_max_rad_s: motor speed bounds [rad/s].
        pwm_poly: (3,) coefficients [c0, c1, c2] of p(ω) = c0 + c1 ω + c2 ω² (eq. 35).
        pwm_min, pwm_max: PWM command limits (normalised duty).
        motor_time_constant_s: first-order motor time constant τ_m [s]; the default Δt of eq. (34).

    ``pwm_min``, ``pwm_max`` and ``motor_time_constant_s`` default to the default vehicle's
    values (0, 1 and 30 ms; :meth:`default`).

    Raises a :class:`indiquad.ParameterError` subclass naming the field on bad values.
    """

    mass_kg: float
    inertia_kg_m2: np.ndarray
    l_x_m: float
    l_y_m: float
    k_tau: float
    k_mu_z: float
    j_rz_kg_m2: float
    omega_min_rad_s: float
    omega_max_rad_s: float
    pwm_poly: np.ndarray
    pwm_min: float = _QUAD_DEFAULTS["pwm_min"]
    pwm_max: float = _QUAD_DEFAULTS["pwm_max"]
    motor_time_constant_s: float = _QUAD_DEFAULTS["motor_time_constant_s"]

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "inertia_kg_m2":
                _set(self, f.name, as_array("quad.inertia_kg_m2", v, (3, 3)))
            elif f.name == "pwm_poly":
                _set(self, f.name, as_array("quad.pwm_poly", v, (3,)))
            else:
                _set(self, f.name, as_float(f"quad.{f.name}", v))
        _core.check_quadrotor(self)

    @classmethod
    def default(cls) -> Quadrotor:
        """The documented default vehicle resembling the paper's 980 g quadrotor."""
        return cls(**_core.default_quadrotor())

    @classmethod
    def racer(cls) -> Quadrotor:
        """A 5-inch racing quadrotor modelled on the TCST 2021 vehicle: 0.609 kg, adjacent motors
        18 cm apart (l_x = l_y = 0.09 m), 4S, 5-inch propellers, thrust-to-weight ≈ 8.2, τ_m =
        33 ms. Every parameter and its source is in the Rust docs of
        ``indi_core::QuadrotorParams::racer``."""
        return cls(**_core.racer_quadrotor())

    @classmethod
    def preset(cls, name: str) -> Quadrotor:
        """The vehicle preset ``name``: one of :data:`VEHICLE_PRESETS` (``"default"``, ``"racer"``)."""
        if name not in VEHICLE_PRESETS:
            raise error(ParameterError, "name", f"unknown vehicle preset {name!r}; expected one of {list(VEHICLE_PRESETS)}", name)
        return getattr(cls, name)()  # type: ignore[no-any-return]

    def g1(self) -> np.ndarray:
        """G1 of eq. (6), (4, 4): maps ω°² to [μ; T]."""
        return _core.effectiveness(self)[0]

    def g2(self) -> np.ndarray:
        """G2 of eq. (7), (4, 4): maps ω̇ to [μ; T]."""
        return _core.effectiveness(self)[1]

    def hover_speed_rad_s(self, gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> float:
        """Per-motor hover speed sqrt(m g / (4 k_τ)) [rad/s]."""
        return float(np.sqrt(self.mass_kg * gravity_m_s2 / (4.0 * self.k_tau)))

    def pwm_of_speed(self, omega_rad_s: Any) -> Any:
        """p(ω) of eq. (35)."""
        c0, c1, c2 = self.pwm_poly
        w = np.asarray(omega_rad_s, dtype=np.float64)
        return c0 + w * (c1 + w * c2)

    def speed_of_pwm(self, pwm: Any, voltage_ratio: float = 1.0) -> Any:
        """p⁻¹(ζ) · V/V_nom: the steady-state motor speed [rad/s] of an ESC that follows
        eq. (35)'s p, for duty ``pwm`` (a float or an array of any shape) at battery voltage
        ``voltage_ratio`` = V/V_nom times the voltage p was measured at.

        This is the ESC contract the controller assumes: ζ = p(ω) holds in steady state at
        V_nom, and a BLDC motor's speed scales with the applied voltage ζ·V. Below the dead band
        (ζ ≤ c0) the speed is 0; the controller's speed bounds are not applied (they are its
        own, not the motor's). A plant built around :class:`Controller` should give the motors
        this target and its first-order lag τ_m (``motor_time_constant_s``).
        """
        ratio = as_float("voltage_ratio", voltage_ratio, finite=True)
        if ratio <= 0.0:
            raise error(NonPositiveParameterError, "voltage_ratio", f"must be > 0, got {ratio}", ratio)
        z = np.asarray(pwm, dtype=np.float64)
        w = np.asarray(_core.speed_of_pwm(self, np.atleast_1d(z))).reshape(z.shape) * ratio
        return float(w) if w.ndim == 0 else w

    def to_dict(self) -> dict[str, Any]:
        """Fields as a dict (arrays copied)."""
        return {f.name: np.array(getattr(self, f.name)) if isinstance(getattr(self, f.name), np.ndarray) else getattr(self, f.name) for f in dataclasses.fields(self)}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Quadrotor):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self))

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Gains:
    """Diagonal gains of eqs. (17), (28) and the integral gain of eq. (35).

    Attributes:
        k_x [1/s²], k_v [1/s], k_a [-]: (3,) gains of eq. (17).
        k_xi [1/s²], k_xi_dot [1/s]: (3,) gains of eq. (28) for [φ, θ, ψ].
        k_i_omega: K_Iω of eq. (35) [PWM duty per rad].
    """

    k_x: np.ndarray
    k_v: np.ndarray
    k_a: np.ndarray
    k_xi: np.ndarray
    k_xi_dot: np.ndarray
    k_i_omega: float

    def __post_init__(self) -> None:
        for name in ("k_x", "k_v", "k_a", "k_xi", "k_xi_dot"):
            _set(self, name, as_array(f"gains.{name}", getattr(self, name), (3,)))
        _set(self, "k_i_omega", as_float("gains.k_i_omega", self.k_i_omega))
        _core.check_gains(self)

    @classmethod
    def default(cls, quad: Quadrotor | None = None, rate_hz: float = 500.0) -> Gains:
        """Vehicle-aware gains for ``quad`` (default vehicle if ``None``) at ``rate_hz``: the
        pole frequencies of :meth:`design_poles` (loop analysis with the vehicle's motor time
        constant, the filter and typical hardware delays) placed by :meth:`from_poles`. For the
        default vehicle at 500 Hz: tilt 14, position 6, yaw 7 rad/s."""
        q = quad if quad is not None else Quadrotor.default()
        return cls(**_core.default_gains(q, rate_hz=as_float("rate_hz", rate_hz, finite=True)))

    @classmethod
    def from_poles(
        cls,
        quad: Quadrotor | None = None,
        *,
        position_omega_rad_s: float,
        tilt_omega_rad_s: float,
        yaw_omega_rad_s: float,
        position_zeta: float = 1.1,
        tilt_zeta: float = 1.0,
        yaw_zeta: float = 1.0,
        k_a: float = 0.0,
        motor_integral_omega_rad_s: float = 5.0,
    ) -> Gains:
        """Pole placement of the linearised loops (``indi_core::Gains::from_poles``): position
        ``(1+K_a) ë + K_v ė + K_x e = 0`` at ``position_omega_rad_s``/``position_zeta``, roll and
        pitch at ``tilt_*``, yaw at ``yaw_*`` (eq. 28), and the eq. (35) integrator bandwidth."""
        q = quad if quad is not None else Quadrotor.default()
        args = {
            "position_omega_rad_s": position_omega_rad_s,
            "position_zeta": position_zeta,
            "k_a": k_a,
            "tilt_omega_rad_s": tilt_omega_rad_s,
            "tilt_zeta": tilt_zeta,
            "yaw_omega_rad_s": yaw_omega_rad_s,
            "yaw_zeta": yaw_zeta,
            "motor_integral_omega_rad_s": motor_integral_omega_rad_s,
        }
        return cls(**_core.gains_from_poles(q, **{k: as_float(k, v) for k, v in args.items()}))

    @staticmethod
    def design_poles(
        quad: Quadrotor | None = None,
        *,
        rate_hz: float = 500.0,
        filter_cutoff_rad_s: float = _DESIGN_DEFAULTS["filter_cutoff_rad_s"],
        imu_delay_s: float = _DESIGN_DEFAULTS["imu_delay_s"],
        actuator_delay_s: float = _DESIGN_DEFAULTS["actuator_delay_s"],
    ) -> dict[str, float]:
        """The pole frequencies chosen by loop analysis for ``quad`` (``indi_core::design``: the
        largest frequencies whose sensitivity peaks stay below 2.0 at the model's motor time
        constant and below 3.0 at ×0.6 and ×1.6, with the filter, motor lag and delays in the
        loop). Pass the result to :meth:`from_poles`."""
        q = quad if quad is not None else Quadrotor.default()
        vals = {"rate_hz": rate_hz, "filter_cutoff_rad_s": filter_cutoff_rad_s, "imu_delay_s": imu_delay_s,
                "actuator_delay_s": actuator_delay_s}
        return dict(_core.design_poles(q, **{k: as_float(k, v, finite=True) for k, v in vals.items()}))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Gains):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self))

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True)
class Features:
    """Switches for each part of the controller (all on = the paper's controller).

    Turning one off substitutes the conventional alternative: linear_indi → model-based
    thrust vector a_c − g i_z; angular_indi → model-based moment JΩ̇_c + Ω×JΩ;
    jerk_feedforward / snap_feedforward → only the yaw derivatives; newton_inversion → one
    linearised step; flatness_with_f_ext → the feed-forward of eqs. (10), (13) evaluated at
    a_ref − g i_z instead of a_ref − g i_z − f̂_ext/m; saturation_priority → Newton iterates only
    clamped to the speed bounds (instead of yaw, then thrust, then roll/pitch giving way);
    measured_thrust_direction → the direction of the eq. (20) thrust vector anchored at the
    modelled τ_f as the paper writes it, instead of the measured specific thrust (a_f^b)_z (not
    in the paper; it keeps a mass model error from scaling the tilt loop);
    unfiltered_rate_feedback → the attitude-rate feedback of eq. (28) on the filtered gyro Ω_f
    as the paper writes it, instead of the unfiltered gyro (not in the paper; the filter's delay
    in the damping term costs the margin that slow motors need).
    """

    linear_indi: bool = _FEATURE_DEFAULTS["linear_indi"]
    angular_indi: bool = _FEATURE_DEFAULTS["angular_indi"]
    jerk_feedforward: bool = _FEATURE_DEFAULTS["jerk_feedforward"]
    snap_feedforward: bool = _FEATURE_DEFAULTS["snap_feedforward"]
    newton_inversion: bool = _FEATURE_DEFAULTS["newton_inversion"]
    flatness_with_f_ext: bool = _FEATURE_DEFAULTS["flatness_with_f_ext"]
    saturation_priority: bool = _FEATURE_DEFAULTS["saturation_priority"]
    measured_thrust_direction: bool = _FEATURE_DEFAULTS["measured_thrust_direction"]
    unfiltered_rate_feedback: bool = _FEATURE_DEFAULTS["unfiltered_rate_feedback"]

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, (bool, np.bool_)):
                raise error(ParameterError, f"features.{f.name}", f"expected a bool, got {v!r}", v)
            _set(self, f.name, bool(v))


_ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True, eq=False)
class FlatOutput:
    """Reference flat outputs σ_ref = [x_ref, ψ_ref] of eq. (8) and their derivatives.

    position [m], velocity [m/s], acceleration [m/s²], jerk [m/s³], snap [m/s⁴] are (3,)
    inertial (z down); yaw [rad], yaw_rate [rad/s], yaw_acc [rad/s²] floats. Values must be finite.
    """

    position: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    jerk: np.ndarray = field(default_factory=lambda: np.zeros(3))
    snap: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw: float = 0.0
    yaw_rate: float = 0.0
    yaw_acc: float = 0.0

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "acceleration", "jerk", "snap"):
            _set(self, name, as_array(f"reference.{name}", getattr(self, name), (3,), finite=True))
        for name in ("yaw", "yaw_rate", "yaw_acc"):
            _set(self, name, as_float(f"reference.{name}", getattr(self, name), finite=True))

    @classmethod
    def hover(cls, position: Any = _ZERO3, yaw: float = 0.0) -> FlatOutput:
        """Hover at ``position`` with heading ``yaw``."""
        return cls(position=position, yaw=yaw)


@dataclass(frozen=True, eq=False)
class Measurement:
    """Sensor data for one controller step.

    Attributes:
        position [m], velocity [m/s]: (3,) inertial, from motion capture.
        rotation: (3, 3) body-to-inertial matrix R = [b_x b_y b_z]. A finite one must pass
            the core's own check, max|RᵀR − I| ≤ ``_core.ROTATION_TOLERANCE`` (1e-2), and have
            det > 0; else :class:`NotOrthonormalError` (``docs/controller-step.md``, "Input
            validation").
        gyro: (3,) body rates [rad/s].
        accel: (3,) body specific force [m/s²] as an accelerometer reads it (hover: [0, 0, −g]).
        motor_speeds: (4,) [rad/s], eq. (6) order.
        mocap_age_s: time since the motion-capture sample arrived at the flight computer [s]
            (default 0: it arrived at this step). The latency compensation propagates the sample
            over ``mocap_age_s + ControllerOptions.mocap_latency_s``. A negative or non-finite
            age, or one older than the controller's IMU history, is not propagated and sets
            ``ControlOutput.latency_uncompensated`` (see ``docs/controller-step.md``).

    Non-finite values are accepted here: the controller replaces such a channel by its last
    valid value and flags it (see :class:`indiquad.Controller`).
    """

    position: np.ndarray
    velocity: np.ndarray
    rotation: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray
    motor_speeds: np.ndarray
    mocap_age_s: float = 0.0

    def __post_init__(self) -> None:
        _set(self, "mocap_age_s", as_float("measurement.mocap_age_s", self.mocap_age_s))
        for name, shape in (("position", (3,)), ("velocity", (3,)), ("rotation", (3, 3)), ("gyro", (3,)), ("accel", (3,)), ("motor_speeds", (4,))):
            _set(self, name, as_array(f"measurement.{name}", getattr(self, name), shape))
        r = self.rotation
        if np.all(np.isfinite(r)):
            err = float(np.max(np.abs(r.T @ r - np.eye(3))))
            if err > _core.ROTATION_TOLERANCE or np.linalg.det(r) < 0.0:
                msg = f"not a rotation matrix (max|RᵀR − I| = {err:.3g}, det = {np.linalg.det(r):.3g})"
                raise error(NotOrthonormalError, "measurement.rotation", msg, err)

    @classmethod
    def from_quaternion(cls, position: Any, velocity: Any, quaternion: Any, gyro: Any, accel: Any, motor_speeds: Any, *, order: str) -> Measurement:
        """Builds the rotation from a unit quaternion (body→inertial, Hamilton).

        ``order`` (required, so that a scipy/RotorPy quaternion is never read the wrong way):
        ``"wxyz"`` (scalar first, as indiquad's :func:`reference_state`) or ``"xyzw"`` (scalar
        last, as ``scipy.spatial.transform.Rotation.as_quat`` and RotorPy). The quaternion is
        normalised; a zero or non-finite quaternion gives a NaN rotation (treated by the
        controller as an invalid attitude sample).
        """
        if order not in ("wxyz", "xyzw"):
            raise error(OutOfRangeError, "order", f"must be 'wxyz' or 'xyzw', got {order!r}", order)
        q = as_array("quaternion", quaternion, (4,))
        return cls(position, velocity, _rotation_of(q, order), gyro, accel, motor_speeds)
