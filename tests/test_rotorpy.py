"""indiquad in RotorPy 3 (an independent simulator): conventions, adapters, closed-loop flights,
and a cross-validation of indiquad's own plant against RotorPy's.

Skipped unless ``rotorpy`` is installed (``pip install indiquad[rotorpy]``).
"""

from __future__ import annotations

import importlib
import math
import subprocess
import sys
from typing import Any

import warnings

import numpy as np
import pytest

rotorpy = pytest.importorskip("rotorpy")

import indiquad as iq  # noqa: E402
from indiquad.errors import ParameterError, RateMismatchError  # noqa: E402
from indiquad.integrations import rotorpy as irp  # noqa: E402
from rotorpy.controllers.quadrotor_control import SE3Control  # noqa: E402
from rotorpy.environments import Environment  # noqa: E402
from rotorpy.trajectories.circular_traj import ThreeDCircularTraj  # noqa: E402
from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

F = np.diag([1.0, -1.0, -1.0])
RATE_HZ = 500.0
BUNDLED = ["px4_sihsim_quadx", "hummingbird", "crazyflie", "crazyfliebrushless"]

# Eq. (36) scaled to px4_sihsim_quadx (1 kg, 4 k_eta ω_max² / m = 20 m/s² of specific thrust):
# k = 0.7, r_xy = 1.5 m, r_z = 0.5 m peaks at ‖a − g‖ = 12.0 m/s² (60 % of the maximum; the
# paper's flights use 52 % (k = 0.9) and 65 % (k = 1.125) of its vehicle's 29 m/s²), 5.1 m/s.
K, R_XY, R_Z = 0.7, 1.5, 0.5


def params(name: str) -> dict[str, Any]:
    qp: dict[str, Any] = importlib.import_module(f"rotorpy.vehicles.{name}_params").quad_params
    return qp


MeanPlusSinusoidWind = irp.MeanPlusSinusoidWind


def windy() -> MeanPlusSinusoidWind:
    return MeanPlusSinusoidWind([1.5, -1.0, 0.0], [1.0, 1.0, 0.3], [0.3, 0.5, 0.7])


def fly(qp: dict[str, Any], controller: Any, trajectory: Any, t_final: float, *, wind: Any = None, aero: bool = True, seed: int = 0) -> dict[str, Any]:
    """One RotorPy flight starting on the reference; returns RotorPy's result dict."""
    x0 = irp.reference_initial_state(qp, trajectory.update(0.0))
    vehicle = Multirotor(qp, initial_state=x0, control_abstraction="cmd_motor_speeds", aero=aero)
    np.random.seed(seed)
    env = Environment(vehicle=vehicle, controller=controller, trajectory=trajectory, wind_profile=wind, sim_rate=RATE_HZ)
    result: dict[str, Any] = env.run(t_final=t_final, terminate=False)
    return result


def rms_pos_err_m(result: dict[str, Any]) -> float:
    e = np.linalg.norm(result["state"]["x"] - result["flat"]["x"], axis=1)
    return float(np.sqrt(np.mean(e**2)))


def heading_up(q_xyzw: Any) -> float:
    r = Rotation.from_quat(q_xyzw).as_matrix()
    return float(np.arctan2(r[1, 0], r[0, 0]))


def plus_frame() -> dict[str, Any]:
    """A synthetic square "+" quadrotor (px4 vehicle with its arms on the body axes)."""
    qp = dict(params("px4_sihsim_quadx"))
    d = 0.24
    qp["rotor_pos"] = {"front": np.array([d, 0, 0]), "left": np.array([0, d, 0]), "back": np.array([-d, 0, 0]), "right": np.array([0, -d, 0])}
    qp["rotor_directions"] = np.array([1, -1, 1, -1])
    qp["Ixx"], qp["Iyy"] = 0.02, 0.03  # unequal, so the rotated inertia has products
    return qp


def reversed_x_frame() -> dict[str, Any]:
    """px4 vehicle with every spin reversed and longer lateral arms (needs a 90° frame offset)."""
    qp = dict(params("px4_sihsim_quadx"))
    qp["rotor_directions"] = -np.asarray(qp["rotor_directions"])
    qp["rotor_pos"] = {k: v * np.array([1.0, 1.3, 1.0]) for k, v in qp["rotor_pos"].items()}
    return qp


# ------------------------------------------------------------------------------------------
# Packaging
# ------------------------------------------------------------------------------------------


def test_import_indiquad_does_not_import_rotorpy() -> None:
    code = "import sys, indiquad, indiquad.integrations.rotorpy; assert 'rotorpy' not in sys.modules, 'imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


# ------------------------------------------------------------------------------------------
# Frame conversions
# ------------------------------------------------------------------------------------------


def test_quaternion_conversions_match_scipy_and_round_trip() -> None:
    rng = np.random.default_rng(1)
    for q in rng.normal(size=(200, 4)):
        q /= np.linalg.norm(q)
        r = irp.quat_xyzw_to_matrix(q)
        np.testing.assert_allclose(r, Rotation.from_quat(q).as_matrix(), atol=1e-12)
        back = irp.matrix_to_quat_xyzw(r)
        np.testing.assert_allclose(back, q if q[3] >= 0 else -q, atol=1e-12)


def test_rotation_up_down_round_trip_and_euler_signs() -> None:
    rng = np.random.default_rng(2)
    for q in rng.normal(size=(50, 4)):
        r = irp.quat_xyzw_to_matrix(q)
        np.testing.assert_allclose(irp.rotation_up_to_down(irp.rotation_up_to_down(r)), r, atol=1e-14)
        d = irp.rotation_up_to_down(r)
        np.testing.assert_allclose(d.T @ d, np.eye(3), atol=1e-12)
        assert np.linalg.det(d) == pytest.approx(1.0)
    # Body x keeps its direction up to the world flip; roll keeps its sign, pitch and yaw flip.
    for axis, sign in (("x", 1.0), ("y", -1.0), ("z", -1.0)):
        d = irp.rotation_up_to_down(Rotation.from_euler(axis, 0.3).as_matrix())
        np.testing.assert_allclose(d, Rotation.from_euler(axis, sign * 0.3).as_matrix(), atol=1e-14)
    # Yaw: heading 30° left of x (z-up) is ψ = −30° in indiquad's z-down ZYX.
    d = irp.rotation_up_to_down(Rotation.from_euler("z", math.radians(30)).as_matrix())
    assert math.degrees(math.atan2(d[1, 0], d[0, 0])) == pytest.approx(-30.0)


def test_flat_output_round_trip_and_signs() -> None:
    flat = {
        "x": np.array([1.0, 2.0, 3.0]),
        "x_dot": np.array([0.1, -0.2, 0.3]),
        "x_ddot": np.array([1.0, 0.0, -1.0]),
        "x_dddot": np.array([-2.0, 5.0, 0.5]),
        "x_ddddot": np.array([3.0, -1.0, 2.0]),
        "yaw": 0.4,
        "yaw_dot": -0.3,
        "yaw_ddot": 0.2,
    }
    f = irp.to_indiquad_flat_output(flat)
    np.testing.assert_array_equal(f.position, [1.0, -2.0, -3.0])
    np.testing.assert_array_equal(f.snap, [3.0, 1.0, -2.0])
    assert (f.yaw, f.yaw_rate, f.yaw_acc) == (-0.4, 0.3, -0.2)
    back = irp.to_rotorpy_flat_output(f)
    assert set(back) == set(flat)
    for k, v in flat.items():
        np.testing.assert_array_equal(back[k], v)
    # Missing higher derivatives are zero; numpy scalars and ints are accepted.
    g = irp.to_indiquad_flat_output({"x": [0, 0, 1], "yaw": np.float64(0.0), "x_dot": np.zeros(3)})
    np.testing.assert_array_equal(g.jerk, np.zeros(3))
    with pytest.raises(iq.ArgumentTypeError):
        irp.to_indiquad_flat_output({"x_dot": np.zeros(3)})


# ------------------------------------------------------------------------------------------
# Vehicle mapping: G1 of eq. (6) against RotorPy's own wrench model
# ------------------------------------------------------------------------------------------


def assert_g1_matches_rotorpy(qp: dict[str, Any]) -> irp.RotorLayout:
    quad, layout = irp.quadrotor_from_params(qp)
    vehicle = Multirotor(qp, aero=False)
    perm = list(layout.permutation)
    to_ctrl = F @ layout.offset_rotation.T
    rng = np.random.default_rng(3)
    for _ in range(20):
        w = rng.uniform(0.2, 1.0, 4) * qp["rotor_speed_max"]
        force_b, moment_b = vehicle.compute_body_wrench(np.zeros(3), w, np.zeros(3))
        expect = np.concatenate([to_ctrl @ moment_b, [-force_b[2]]])
        np.testing.assert_allclose(quad.g1() @ w[perm] ** 2, expect, rtol=1e-10, atol=1e-12 * np.abs(expect).max())
        np.testing.assert_allclose(force_b[:2], 0.0, atol=1e-12)
    return layout


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_vehicle_g1_matches_rotorpy_wrench(name: str) -> None:
    layout = assert_g1_matches_rotorpy(params(name))
    assert layout.frame_offset_rad == 0.0
    expected = {"px4_sihsim_quadx": (2, 0, 3, 1)}.get(name, (0, 1, 2, 3))
    assert layout.permutation == expected


def test_px4_mapping_values() -> None:
    qp = params("px4_sihsim_quadx")
    quad, layout = irp.quadrotor_from_params(qp)
    assert layout.rotor_keys == ("r3", "r1", "r4", "r2")  # PX4 order: 1 FR, 2 RL, 3 FL, 4 RR
    assert (quad.mass_kg, quad.l_x_m, quad.l_y_m) == (1.0, 0.17, 0.17)
    np.testing.assert_allclose(quad.inertia_kg_m2, np.diag([0.025, 0.025, 0.030]))
    assert (quad.k_tau, quad.k_mu_z, quad.j_rz_kg_m2) == (5e-6, 1e-7, 0.0)
    assert (quad.omega_min_rad_s, quad.omega_max_rad_s, quad.motor_time_constant_s) == (0.0, 1000.0, 0.05)
    np.testing.assert_array_equal(quad.g2(), np.zeros((4, 4)))


@pytest.mark.parametrize("make, alpha_deg", [(plus_frame, -45.0), (reversed_x_frame, 90.0)])
def test_rotated_frames_g1_matches_rotorpy_wrench(make: Any, alpha_deg: float) -> None:
    qp = make()
    layout = assert_g1_matches_rotorpy(qp)
    assert math.degrees(layout.frame_offset_rad) == pytest.approx(alpha_deg)
    qp2 = dict(qp)
    qp2["rotor_directions"] = -np.asarray(qp["rotor_directions"])
    layout2 = assert_g1_matches_rotorpy(qp2)
    assert layout2.frame_offset_rad != layout.frame_offset_rad


def test_unrepresentable_vehicles_are_refused() -> None:
    base = params("px4_sihsim_quadx")
    asym = dict(base)
    asym["rotor_pos"] = dict(base["rotor_pos"], r1=base["rotor_pos"]["r1"] * 1.1)
    same_spin = dict(base)
    same_spin["rotor_directions"] = np.array([1, -1, 1, -1])  # neighbours, not diagonals, alike
    hexa = dict(base)
    hexa["num_rotors"] = 6
    for qp in (asym, same_spin, hexa):
        with pytest.raises(irp.UnsupportedVehicleError) as info:
            irp.IndiController(qp, rate_hz=RATE_HZ)
        assert isinstance(info.value, ParameterError) and isinstance(info.value, ValueError)
        assert info.value.param is not None and info.value.param.startswith("quad_params")
    assert "arms are not symmetric" in str(pytest.raises(irp.UnsupportedVehicleError, irp.rotor_layout, asym).value)
    missing = {k: v for k, v in base.items() if k != "k_m"}
    with pytest.raises(ParameterError, match="k_m"):
        irp.quadrotor_from_params(missing)


# ------------------------------------------------------------------------------------------
# Trajectory adapters against eq. (36)
# ------------------------------------------------------------------------------------------


def eq36_up(t: float, k: float, r_xy: float, r_z: float, yaw_rate: float) -> tuple[np.ndarray, float]:
    """Eq. (36) written out (inertial z down), then mapped to RotorPy's z-up world."""
    x = r_xy * (math.sin(k * t) + math.cos(k * t) - math.cos(2 * k * t))
    y = r_xy * (math.cos(k * t) - math.cos(2 * k * t) + math.cos(2 * k * t / 3) - 1)
    z = r_z * (math.cos(2 * k * t) + math.sin(k * t) - 1)
    return np.array([x, -y, -z]), -yaw_rate * t


def test_as_rotorpy_trajectory_is_eq36_in_z_up() -> None:
    lis = iq.trajectories.Lissajous(k=0.9, yaw_rate=0.5, r_xy=1.5, r_z=0.5)
    rp = irp.as_rotorpy_trajectory(lis)
    h = 1e-4
    for t in np.linspace(0.0, 20.0, 23):
        out = rp.update(t)
        assert set(out) == {"x", "x_dot", "x_ddot", "x_dddot", "x_ddddot", "yaw", "yaw_dot", "yaw_ddot"}
        x, yaw = eq36_up(t, 0.9, 1.5, 0.5, 0.5)
        np.testing.assert_allclose(out["x"], x, atol=1e-12)
        assert out["yaw"] == pytest.approx(yaw, abs=1e-12)
        assert (out["yaw_dot"], out["yaw_ddot"]) == (-0.5, 0.0)
        # Each derivative is the central difference of the one before it (z-up throughout).
        lo, hi = rp.update(t - h), rp.update(t + h)
        for a, b in (("x", "x_dot"), ("x_dot", "x_ddot"), ("x_ddot", "x_dddot"), ("x_dddot", "x_ddddot")):
            np.testing.assert_allclose((hi[a] - lo[a]) / (2 * h), out[b], rtol=1e-6, atol=1e-6)
    nan = rp.update(math.inf)
    assert np.all(np.isnan(nan["x"])) and math.isnan(nan["yaw"])


def test_from_rotorpy_trajectory_round_trip_and_native() -> None:
    lis = iq.trajectories.Lissajous(k=1.125, yaw_rate=math.pi)
    back = irp.from_rotorpy_trajectory(irp.as_rotorpy_trajectory(lis))
    assert back.lap_time_s is None
    for t in np.linspace(0.0, 16.0, 17):
        a, b = lis.flat_output(t), back.flat_output(t)
        assert isinstance(b, iq.FlatOutput)
        for name in ("position", "velocity", "acceleration", "jerk", "snap"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert (a.yaw, a.yaw_rate, a.yaw_acc) == (b.yaw, b.yaw_rate, b.yaw_acc)
    # A RotorPy trajectory (circle in z-up) comes out z-down with eq. (8) derivatives.
    circ = ThreeDCircularTraj(center=np.array([0.0, 0.0, 1.0]), radius=np.array([1.0, 1.0, 0.5]), freq=np.array([0.2, 0.2, 0.1]))
    f = irp.from_rotorpy_trajectory(circ).flat_output(1.3)
    d = circ.update(1.3)
    np.testing.assert_allclose(f.position, F @ d["x"])
    np.testing.assert_allclose(f.snap, F @ d["x_ddddot"])
    assert f.position[2] < 0.0  # 1 m up is z = −1 m


# ------------------------------------------------------------------------------------------
# Measurements
# ------------------------------------------------------------------------------------------


def test_accelerometer_from_differenced_velocity_matches_rotorpy_imu_ground_truth() -> None:
    """The reading made from RotorPy's velocity (noise off) against RotorPy's own noise-free IMU
    (which uses the plant's true v̇). Our difference quotient is the mean acceleration over the
    last step, rotated with the current attitude, so both are compared in the world frame, ours
    with the mean of RotorPy's readings at the two ends of the step."""
    qp = params("px4_sihsim_quadx")
    traj = irp.as_rotorpy_trajectory(iq.trajectories.Lissajous(k=K, yaw_rate=1.0, r_xy=R_XY, r_z=R_Z))
    ctrl = irp.IndiController(qp, rate_hz=RATE_HZ, imu_noise=False)
    readings = []
    update = ctrl.update

    def logged(t: float, state: Any, flat: Any) -> dict[str, Any]:
        out = update(t, state, flat)
        assert ctrl.last_measurement is not None
        readings.append(np.array(ctrl.last_measurement.accel))
        return out

    ctrl.update = logged  # type: ignore[method-assign]
    res = fly(qp, ctrl, traj, 1.0, wind=windy())
    r_up = np.array([irp.quat_xyzw_to_matrix(q) for q in res["state"]["q"]])
    gt_world = np.einsum("kij,kj->ki", r_up, res["imu_gt"]["accel"])
    ours_world = np.einsum("kij,kj->ki", r_up[1:], (F @ np.array(readings)[1:].T).T)  # FRD → FLU → world
    assert np.max(np.abs(ours_world - 0.5 * (gt_world[:-1] + gt_world[1:]))) < 1.04e-4  # 2x the measured 5.2e-5 m/s²
    assert float(np.median(np.linalg.norm(ours_world, axis=1))) > 9.0  # |a − g| ≈ 10.8 m/s²
    # Gyro: the true body rate, FLU → FRD.
    assert ctrl.last_measurement is not None
    np.testing.assert_allclose(ctrl.last_measurement.gyro, F @ res["state"]["w"][-1], atol=1e-12)


def test_rate_mismatch_and_missing_rotor_speeds_are_reported() -> None:
    qp = params("hummingbird")
    ctrl = irp.IndiController(qp, rate_hz=100.0)
    state = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3), "rotor_speeds": np.full(4, 470.0)}
    flat = irp.as_rotorpy_trajectory(iq.trajectories.Lissajous(k=0.5)).update(0.0)
    out = ctrl.update(0.0, state, flat)
    assert set(out) == {"cmd_motor_speeds", "cmd_motor_thrusts", "cmd_thrust", "cmd_moment", "cmd_q", "f_ext_est", "saturated", "failsafe"}
    with pytest.raises(RateMismatchError, match="sim_rate"):
        ctrl.update(0.002, state, flat)
    ctrl.update(0.0, state, flat)  # t going back starts a new run
    assert set(ctrl.update(0.01, state, flat)) == set(out)
    with pytest.raises(irp.RotorPyStateError, match="rotor_speeds"):
        ctrl.update(0.02, {k: v for k, v in state.items() if k != "rotor_speeds"}, flat)


def test_rate_is_measured_when_not_given_and_checked_after() -> None:
    """Without ``rate_hz``, the second call's step sets the rate; from then on the controller
    is exactly the one built at that rate (noise off: the same outputs, bit for bit), and a
    step that changes later raises RateMismatchError."""
    qp = params("hummingbird")
    traj = irp.as_rotorpy_trajectory(iq.trajectories.Lissajous(k=0.5))
    measured = irp.IndiController(qp, imu_noise=False)
    fixed = irp.IndiController(qp, rate_hz=400.0, imu_noise=False)
    assert not measured.rate_fixed and measured.rate_hz == irp.ROTORPY_DEFAULT_SIM_RATE_HZ
    rng = np.random.default_rng(1)
    for i in range(20):
        t = i / 400.0
        state = {"x": rng.normal(0, 0.01, 3), "v": rng.normal(0, 0.1, 3), "q": np.array([0, 0, 0, 1.0]),
                 "w": rng.normal(0, 0.1, 3), "rotor_speeds": np.full(4, 470.0) + rng.normal(0, 5, 4)}
        a, b = measured.update(t, state, traj.update(t)), fixed.update(t, state, traj.update(t))
        if i >= 1:
            assert measured.rate_hz == 400.0
            for k in a:
                np.testing.assert_array_equal(a[k], b[k], err_msg=f"{k} at call {i}")
    with pytest.raises(RateMismatchError, match="changed after the rate was measured"):
        measured.update(20 / 400.0 + 1 / 200.0, state, traj.update(0.0))


@pytest.mark.parametrize("sim_rate", [250.0, 1000.0])
def test_default_controller_flies_at_any_sim_rate(sim_rate: float) -> None:
    """``IndiController(quad_params)`` in an Environment at a sim_rate it is not told (before:
    RateMismatchError at every rate but 100 Hz). Hover-speed Lissajous, hummingbird: 0.5 s
    (measured RMS 0.47 mm at 250 Hz, 0.41 mm at 1000 Hz over 1 s)."""
    qp = params("hummingbird")
    traj = irp.as_rotorpy_trajectory(iq.trajectories.Lissajous(k=0.5, r_xy=0.5, r_z=0.2))
    ctrl = irp.IndiController(qp)
    x0 = irp.reference_initial_state(qp, traj.update(0.0))
    vehicle = Multirotor(qp, initial_state=x0, control_abstraction="cmd_motor_speeds")
    np.random.seed(0)
    env = Environment(vehicle=vehicle, controller=ctrl, trajectory=traj, sim_rate=sim_rate)
    res = env.run(t_final=0.5, terminate=False)
    assert ctrl.rate_hz == sim_rate
    assert rms_pos_err_m(res) < 2e-3


def test_measured_rate_flies_like_the_given_one() -> None:
    """At 500 Hz the measured-rate controller differs from ``rate_hz=500`` only by its first
    command (from the provisional 100 Hz build): positions within 0.1 mm over 1 s (measured
    9.5 µm)."""
    qp = params("hummingbird")
    traj = irp.as_rotorpy_trajectory(iq.trajectories.Lissajous(k=0.5, r_xy=0.5, r_z=0.2))
    runs = []
    for ctrl in (irp.IndiController(qp), irp.IndiController(qp, rate_hz=500.0)):
        x0 = irp.reference_initial_state(qp, traj.update(0.0))
        vehicle = Multirotor(qp, initial_state=x0, control_abstraction="cmd_motor_speeds")
        np.random.seed(0)
        env = Environment(vehicle=vehicle, controller=ctrl, trajectory=traj, sim_rate=500.0)
        runs.append(env.run(t_final=1.0, terminate=False))
    assert np.abs(runs[0]["state"]["x"] - runs[1]["state"]["x"]).max() < 1e-4


def test_rotorpy_errors_live_in_indiquad_errors() -> None:
    assert irp.UnsupportedVehicleError is iq.errors.UnsupportedVehicleError
    assert irp.RotorPyStateError is iq.errors.RotorPyStateError
    assert issubclass(irp.UnsupportedVehicleError, iq.ParameterError)
    assert issubclass(irp.RotorPyStateError, iq.IndiquadError)


# ------------------------------------------------------------------------------------------
# Closed-loop flights in RotorPy
# ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def px4_flights() -> dict[str, dict[str, Any]]:
    qp = params("px4_sihsim_quadx")
    traj = irp.as_rotorpy_trajectory(iq.trajectories.Lissajous(k=K, r_xy=R_XY, r_z=R_Z))
    return {
        "indi": fly(qp, irp.IndiController(qp, rate_hz=RATE_HZ), traj, 6.0, wind=windy()),
        "se3": fly(qp, SE3Control(qp), traj, 6.0, wind=windy()),
    }


def test_px4_trajectory_is_within_limits() -> None:
    qp = params("px4_sihsim_quadx")
    lis = iq.trajectories.Lissajous(k=K, r_xy=R_XY, r_z=R_Z)
    t = np.linspace(0.0, lis.lap_time_s or 0.0, 2000)
    acc = np.array([lis.flat_output(s).acceleration for s in t])
    peak = float(np.max(np.linalg.norm(acc - [0.0, 0.0, irp.ROTORPY_GRAVITY_M_S2], axis=1)))
    limit = 4 * qp["k_eta"] * qp["rotor_speed_max"] ** 2 / qp["mass"]
    assert 0.55 * limit < peak < 0.65 * limit  # 12.0 of 20 m/s²


def test_px4_indi_beats_se3_with_aero_and_wind(px4_flights: dict[str, dict[str, Any]]) -> None:
    """Measured (6 s, seed 0): indiquad 0.41 cm RMS, SE3 8.38 cm, ratio 20.3, with the
    vehicle-aware default gains (tilt 9.75, position 4.18 rad/s for this 50 ms-motor vehicle,
    designed for hardware delays). The fixed tilt-15 / position-6 gains used before gave 0.20 cm
    here, but left the vehicle 1.37 m off after 6 s from a 0.2 m start offset."""
    indi, se3 = (rms_pos_err_m(px4_flights[k]) for k in ("indi", "se3"))
    for r in px4_flights.values():
        assert r["exit"].name == "TIMEOUT"
    assert indi < 0.006
    assert se3 / indi > 15.0
    # Pinned (README "RotorPy", the 6 s run): 5 % both ways, like tests/test_readme_figures.py.
    assert indi * 100 == pytest.approx(0.41, rel=0.05)
    assert se3 / indi == pytest.approx(20.3, rel=0.05)
    control = px4_flights["indi"]["control"]
    assert not control["failsafe"].any() and not control["saturated"].any()


def test_hummingbird_smoke() -> None:
    """Rotor drag, translational lift and 5 ms motors (measured: 0.18 cm RMS over 2 s)."""
    qp = params("hummingbird")
    traj = irp.as_rotorpy_trajectory(iq.trajectories.Lissajous(k=K, r_xy=R_XY, r_z=R_Z))
    res = fly(qp, irp.IndiController(qp, rate_hz=RATE_HZ), traj, 2.0, wind=windy())
    assert rms_pos_err_m(res) < 0.0036  # 2x the measured 0.18 cm
    assert not res["control"]["failsafe"].any()


@pytest.mark.parametrize("make", [iq.trajectories.vertical_loop, iq.trajectories.barrel_roll])
def test_hummingbird_flies_the_maneuvers_through_inverted_flight(make: Any) -> None:
    """The quaternion law (the default) in RotorPy's plant, with rotor drag: a vertical loop and a
    barrel roll (tilt through 180°, hover to hover; measured 0.97 / 1.01 cm RMS, 2.5 cm max).
    The px4 vehicle (T/W 2.04) cannot give the 2.2 g these need; the hummingbird has T/W 10."""
    qp = params("hummingbird")
    m = make()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", iq.ConventionWarning)
        res = fly(qp, irp.IndiController(qp, rate_hz=RATE_HZ), irp.as_rotorpy_trajectory(m), m.lap_time_s + 1.0)
    assert [str(w.message) for w in caught if issubclass(w.category, iq.ConventionWarning)] == []  # no false alarm
    assert rms_pos_err_m(res) < 0.015
    # Pinned to the README's figures (5 % both ways): loop 0.97 cm, barrel roll 1.01 cm.
    want = {iq.trajectories.vertical_loop: 0.97, iq.trajectories.barrel_roll: 1.01}[make]
    assert rms_pos_err_m(res) * 100 == pytest.approx(want, rel=0.05)
    assert not res["control"]["failsafe"].any()
    # It really went upside down: body z (RotorPy FLU, up) pointed down at some point.
    up_z = Rotation.from_quat(res["state"]["q"]).as_matrix()[:, 2, 2]
    assert up_z.min() < -0.95


def px4_frame() -> dict[str, Any]:
    return params("px4_sihsim_quadx")


@pytest.mark.parametrize("make", [px4_frame, plus_frame, reversed_x_frame])
def test_controller_frames_fly_track_yaw_and_report_commands(make: Any) -> None:
    """Measured over 1.5 s, all three frames: 0.040 cm RMS, yaw 0.017° RMS; cmd_q within 0.18° of
    the attitude; cmd_thrust / cmd_moment equal to RotorPy's wrench of cmd_motor_speeds. The
    bounds are 2x the measured values."""
    qp = make()
    traj = irp.as_rotorpy_trajectory(iq.trajectories.Lissajous(k=0.5, yaw_rate=0.5, r_xy=1.0, r_z=0.3))
    res = fly(qp, irp.IndiController(qp, rate_hz=RATE_HZ), traj, 1.5)
    assert rms_pos_err_m(res) < 0.0008
    yaw_err = [math.remainder(heading_up(q) - y, 2 * math.pi) for q, y in zip(res["state"]["q"], res["flat"]["yaw"])]
    assert math.degrees(float(np.sqrt(np.mean(np.square(yaw_err))))) < 0.035
    control = res["control"]
    angles = [(Rotation.from_quat(a).inv() * Rotation.from_quat(c)).magnitude() for a, c in zip(res["state"]["q"], control["cmd_q"])]
    assert math.degrees(max(angles)) < 0.36
    force_b, moment_b = Multirotor(qp, aero=False).compute_body_wrench(np.zeros(3), control["cmd_motor_speeds"][-1], np.zeros(3))
    assert control["cmd_thrust"][-1] == pytest.approx(force_b[2], rel=1e-6)
    np.testing.assert_allclose(control["cmd_moment"][-1], moment_b, rtol=1e-5, atol=1e-7)


# ------------------------------------------------------------------------------------------
# indiquad's plant against RotorPy's
# ------------------------------------------------------------------------------------------


# What each simulator models, and where they overlap (RotorPy 3's Multirotor with aero=True,
# rotorpy/vehicles/multirotor.py, compute_body_wrench; indiquad: crates/indi-sim aero.rs,
# dynamics.rs):
#
# | effect | RotorPy | indiquad | cross-checked |
# |---|---|---|---|
# | parasitic drag | −‖v_a‖ diag(c_Dx, c_Dy, c_Dz) v_a, body axes | −½ρ C_D A ‖v_a‖ v_a, isotropic | isotropic c_D (px4) |
# | rotor drag (H force), induced inflow | −ω_i diag(k_d, k_d, k_z) v_i per rotor at its hub, v_i = v_a + Ω × r_i | −m R diag(d) Rᵀ v_a, independent of ω | at the hover speed ω_0 (below) |
# | rotational damping | from Ω × r_i in the H force: c = ω_0 (k_z Σy², k_z Σx², k_d Σ(x²+y²)) | −c ∘ Ω (aero_moment) | with the H force |
# | wind | airspeed offset of every aero term | same (constant, gusts) | constant |
# | translational lift k_h, flapping moment k_flap | yes | no | — |
# | rotor inertia: J_rz ω̇ reaction (G2), gyroscopic moment | no | yes | — |
# | battery sag, ESC map and mismatch, asymmetric speed-dependent τ_m, sensor delays and noise, mocap latency, encoder quantisation, CoM offset, rotor faults, scheduled disturbances | no (IMU noise, motor noise, ground contact only) | yes | — |
#
# Where the model forms differ: RotorPy's H force scales with each rotor's speed, so away from
# hover (more thrust, differential speeds for moments) it differs from indiquad's constant D and
# also produces a moment Σ r_i × H_i that indiquad lacks; the test below replaces RotorPy's
# rotor speeds by ω_0 in its aero terms (its own compute_body_wrench, evaluated twice) and
# measures how far the unmodified RotorPy is.


def _hover_speed_aero(qp: dict[str, Any], w0: float) -> Any:
    """RotorPy's compute_body_wrench with its aero terms evaluated at the hover speed ω_0 on
    every rotor (thrust and yaw moments at the actual speeds)."""
    aero, plain = Multirotor(qp, aero=True), Multirotor(qp, aero=False)
    hover = np.full(4, w0)

    def wrench(body_rates: Any, rotor_speeds: Any, airspeed: Any) -> tuple[np.ndarray, np.ndarray]:
        f, m = plain.compute_body_wrench(body_rates, rotor_speeds, airspeed)
        fa, ma = aero.compute_body_wrench(body_rates, hover, airspeed)
        fp, mp = plain.compute_body_wrench(body_rates, hover, airspeed)
        return f + fa - fp, m + ma - mp

    return wrench


def _rotor_drag_params(qp: dict[str, Any], w0: float, damping: np.ndarray) -> tuple[dict[str, Any], np.ndarray]:
    """(RotorPy params, indiquad rotor_drag_per_s) whose rotor drag at ω_0 is the same model:
    k_z and k_d chosen so that RotorPy's Ω × r_i damping equals indiquad's fixed aero-moment
    damping c (RotorPy's own wrench, measured per unit k), and d = 4 ω_0 (k_d, k_d, k_z)/m."""
    unit = dict(qp, k_d=1.0, k_z=1.0, k_h=0.0, k_flap=0.0, c_Dx=0.0, c_Dy=0.0, c_Dz=0.0)
    per_k = np.array([
        Multirotor(unit, aero=True).compute_body_wrench(e, np.full(4, w0), np.zeros(3))[1] @ e
        - Multirotor(unit, aero=False).compute_body_wrench(e, np.full(4, w0), np.zeros(3))[1] @ e
        for e in np.eye(3)
    ])  # −c per unit k_z (x, y) and per unit k_d (z)
    k_z, k_d = -damping[0] / per_k[0], -damping[2] / per_k[2]
    assert abs(-k_z * per_k[1] - damping[1]) < 1e-12  # a symmetric frame: c_x = c_y
    out = dict(qp, k_d=k_d, k_z=k_z)
    return out, 4.0 * w0 * np.array([k_d, k_d, k_z]) / qp["mass"]


def _replay_in_rotorpy(qp: dict[str, Any], plant: Any, wind_up: np.ndarray, wrench: Any = None, aero: bool = True) -> tuple[np.ndarray, float]:
    """Fly eq. (36) closed-loop for 3 s in indiquad's ``plant``, replay its motor-speed inputs
    (ESC targets p⁻¹(ζ) = ζ ω_max) open-loop into RotorPy's plant from the same initial state
    with RotorPy's g set to indiquad's; ``wrench`` replaces RotorPy's compute_body_wrench.
    Returns the worst (position, attitude, motor-speed) difference and the distance flown."""
    quad, layout = irp.quadrotor_from_params(qp)
    perm = list(layout.permutation)
    flight = iq.simulate(iq.trajectories.Lissajous(k=K, r_xy=R_XY, r_z=R_Z), quad=quad, plant=plant, duration_s=3.0, rate_hz=RATE_HZ)

    def r_down(q_wxyz: Any) -> np.ndarray:
        w, x, y, z = q_wxyz
        return irp.quat_xyzw_to_matrix([x, y, z, w])

    speeds = np.empty(4)
    speeds[perm] = flight.motor_speed_rad_s[0]
    state = {
        "x": F @ flight.position_m[0],
        "v": F @ flight.velocity_m_s[0],
        "q": irp.matrix_to_quat_xyzw(irp.rotation_up_to_down(r_down(flight.quaternion_wxyz[0]))),
        "w": F @ flight.body_rate_rad_s[0],
        "wind": wind_up,
        "rotor_speeds": speeds,
    }
    vehicle = Multirotor(qp, initial_state=state, control_abstraction="cmd_motor_speeds", aero=aero)
    vehicle.g = iq.STANDARD_GRAVITY_M_S2
    vehicle.weight = np.array([0.0, 0.0, -vehicle.mass * vehicle.g])
    if wrench is not None:
        vehicle.compute_body_wrench = wrench
    dt = float(flight.time_s[1] - flight.time_s[0])
    worst = np.zeros(3)
    for k in range(len(flight.time_s) - 1):
        cmd = np.empty(4)
        cmd[perm] = np.clip(flight.cmd_pwm[k] * quad.omega_max_rad_s, 0.0, quad.omega_max_rad_s)
        state["wind"] = wind_up
        state = vehicle.step(state, {"cmd_motor_speeds": cmd}, dt)
        d = r_down(flight.quaternion_wxyz[k + 1]).T @ irp.rotation_up_to_down(irp.quat_xyzw_to_matrix(state["q"]))
        att = 0.5 * np.linalg.norm([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]])
        errs = [
            np.linalg.norm(F @ state["x"] - flight.position_m[k + 1]),
            att,
            np.max(np.abs(state["rotor_speeds"][perm] - flight.motor_speed_rad_s[k + 1])),
        ]
        worst = np.maximum(worst, errs)
    travelled = float(np.sum(np.linalg.norm(np.diff(flight.position_m, axis=0), axis=1)))
    return worst, travelled


@pytest.mark.parametrize("effects", ["body drag", "rotor drag"])
def test_indiquad_plant_matches_rotorpy_plant_on_the_same_motor_inputs(effects: str) -> None:
    """indiquad's plant cannot be driven open-loop from Python, so: fly eq. (36) closed-loop in
    indiquad's plant (ideal, plus an effect both simulators model, in constant wind), then
    replay its motor-speed inputs open-loop into RotorPy's plant (``_replay_in_rotorpy``).

    * body drag: isotropic parasitic drag (px4's c_D = 1e-2 on every axis, C_D A = 2 c_D / ρ).
      Measured over 3 s (6.6 m flown): positions within 3.1e-12 m, attitudes 4.7e-13 rad,
      motor speeds 3.6e-9 rad/s; without RotorPy's aero the replay is 10 cm off.
    * rotor drag: RotorPy's H force with induced inflow (k_d = 3.09e-6, k_z = 1.24e-5 kg/rad)
      against indiquad's rotor drag d = (0.0087, 0.0087, 0.035) 1/s with its aero-moment
      damping c = (1.0, 1.0, 0.5)e-3 N·m·s/rad (fixed in indiquad: it sets k_z and k_d),
      RotorPy's aero terms at the hover speed (the table above). Measured: 2.2e-12 m,
      4.5e-13 rad, 3.5e-9 rad/s; without RotorPy's aero 45 cm and 3.1° off. RotorPy's own H
      force at the rotor speeds as flown (the model-form difference) is 5.0 mm and 0.034° off.

    The agreement is at rounding level (RotorPy's solve_ivp against indiquad's RK4, both far
    below their truncation error at this step), so its bounds are not 2× the measured value:
    1e-10 m, 1e-11 rad and 1e-7 rad/s leave room for another platform's arithmetic and are
    still 10⁹ below the effects. The model-form difference is held within ½× and 2× of its
    measured value."""
    qp = dict(params("px4_sihsim_quadx"))
    w0 = math.sqrt(qp["mass"] * iq.STANDARD_GRAVITY_M_S2 / (4.0 * qp["k_eta"]))
    wind_up = np.array([1.5, -1.0, 0.3])
    plant = iq.Plant.ideal().replace(constant_wind=True, wind_mean_m_s=F @ wind_up)
    wrench = None
    if effects == "body drag":
        plant = plant.replace(body_drag=True, body_cd_a_m2=2 * qp["c_Dx"] / plant.air_density_kg_m3)
    else:
        qp.update(c_Dx=0.0, c_Dy=0.0, c_Dz=0.0)
        qp, d = _rotor_drag_params(qp, w0, np.array([1.0e-3, 1.0e-3, 0.5e-3]))
        np.testing.assert_allclose(d, [0.00865, 0.00865, 0.0346], rtol=2e-3)
        plant = plant.replace(rotor_drag=True, rotor_drag_per_s=d, aero_moment=True)
        wrench = _hover_speed_aero(qp, w0)
    worst, travelled = _replay_in_rotorpy(qp, plant, wind_up, wrench)
    assert travelled > 6.0  # 6.56 m
    print(effects, "worst position, attitude, motor-speed difference:", worst)
    assert worst[0] < 1e-10 and worst[1] < 1e-11 and worst[2] < 1e-7
    if wrench is not None:
        raw, _ = _replay_in_rotorpy(qp, plant, wind_up)
        print("RotorPy's own H force (rotor speeds as flown):", raw)
        assert 2.5e-3 < raw[0] < 1.0e-2 and 3.0e-4 < raw[1] < 1.2e-3


def _design_entry() -> dict[str, Any]:
    """The results file's ``rotorpy-design`` table (README "Default gains"), by vehicle."""
    import pathlib

    from indiquad import results

    entry = results.load(pathlib.Path(__file__).resolve().parents[1] / results.DEFAULT_FILE)["tables"]["rotorpy-design"]
    s = entry["setup"]
    assert (s["rate_hz"], s["seed"], s["offset_m"], s["settle_s"], s["rest_flight_s"], s["score_from_s"]) == (RATE_HZ, 0, 0.2, 5.0, 10.0, 5.0)
    return {r["vehicle"]: r for r in entry["data"]}


@pytest.mark.parametrize("name", ["px4_sihsim_quadx", "hummingbird", "crazyflie"])
def test_default_gains_settle_every_bundled_vehicle_from_a_20_cm_offset(name: str) -> None:
    """Issue target: the vehicle-aware default gains settle from a 0.2 m start offset to within
    2 cm in 5 s (aerodynamics on, seed 0). The error at 5 s and the designed pole frequencies
    are pinned (5 %) to the results file that the README renders (measured 0.839 / 0.0064 /
    0.798 cm). With the fixed tilt-15 / position-6 gains of the previous default the px4 vehicle
    was still 1.37 m off after 6 s."""
    from rotorpy.trajectories.hover_traj import HoverTraj

    want = _design_entry()[name]
    qp = params(name)
    quad = irp.quadrotor_from_params(qp)[0]
    poles = iq.Gains.design_poles(quad, rate_hz=RATE_HZ)
    assert quad.motor_time_constant_s * 1e3 == pytest.approx(want["tau_m_ms"], rel=1e-9)
    for key in ("tilt_omega_rad_s", "position_omega_rad_s"):
        assert poles[key] == pytest.approx(want[key], rel=0.05), (name, key, poles[key])
    traj = HoverTraj(x0=np.zeros(3))
    x0 = irp.reference_initial_state(qp, traj.update(0.0))
    x0["x"] = x0["x"] + np.array([0.2, 0.0, 0.0])
    vehicle = Multirotor(qp, initial_state=x0, control_abstraction="cmd_motor_speeds", aero=True)
    np.random.seed(0)
    env = Environment(vehicle=vehicle, controller=irp.IndiController(qp, rate_hz=RATE_HZ), trajectory=traj, sim_rate=RATE_HZ)
    r = env.run(t_final=5.0, terminate=False)
    err = np.linalg.norm(r["state"]["x"] - r["flat"]["x"], axis=1)
    assert err[0] == pytest.approx(0.2, abs=1e-9)
    assert err[-1] < 0.02, f"{name}: {err[-1]:.4f} m after 5 s"  # the target
    assert err[-1] * 100 == pytest.approx(want["settled_err_cm"], rel=0.05), (name, err[-1])


@pytest.mark.parametrize("name", ["px4_sihsim_quadx", "hummingbird", "crazyflie"])
def test_default_gains_fly_eq36_from_rest(name: str) -> None:
    """README "Default gains": eq. (36) (k 0.7 / 0.7 / 0.5, r_xy 1.5 m, r_z 0.5 m) flown from rest
    at its start point for 10 s (aerodynamics on, no wind, seed 0): the RMS error from 5 s on
    pinned (5 %) to the results file, and no motor at a bound from 5 s on, as the file says."""
    want = _design_entry()[name]
    qp = params(name)
    traj = irp.as_rotorpy_trajectory(iq.trajectories.Lissajous(k=want["k_rad_s"], r_xy=1.5, r_z=0.5))
    x0 = irp.reference_initial_state(qp, traj.update(0.0))
    x0["v"] = np.zeros(3)
    assert np.linalg.norm(traj.update(0.0)["x_dot"]) > 0.5  # the reference does not start at rest
    vehicle = Multirotor(qp, initial_state=x0, control_abstraction="cmd_motor_speeds", aero=True)
    np.random.seed(0)
    ctrl = irp.IndiController(qp, rate_hz=RATE_HZ, first_accel="rest")
    r = Environment(vehicle=vehicle, controller=ctrl, trajectory=traj, sim_rate=RATE_HZ).run(t_final=10.0, terminate=False)
    assert r["exit"].name == "TIMEOUT"
    late = np.asarray(r["time"]) >= 5.0
    err = np.linalg.norm(r["state"]["x"] - r["flat"]["x"], axis=1)[late]
    rms_cm = float(np.sqrt(np.mean(err**2))) * 100
    assert rms_cm == pytest.approx(want["rest_rms_cm"], rel=0.05), (name, rms_cm)
    sat = np.asarray(r["control"]["saturated"])
    assert bool(sat[late].any()) == want["rest_saturated_late"] and bool(sat.any()) == want["rest_saturated_any"]
    assert not want["rest_saturated_late"]  # the README's claim


def test_imu_noise_is_reproducible_by_seed_and_leaves_the_global_state_alone() -> None:
    """Two identical default runs give the same flight (RotorPy's Imu draws from numpy's global
    state; the controller swaps its own seeded state in around each draw)."""
    qp = params("hummingbird")
    traj = irp.as_rotorpy_trajectory(iq.trajectories.Lissajous(k=K, r_xy=R_XY, r_z=R_Z))

    def run(**kw: Any) -> np.ndarray:
        x0 = irp.reference_initial_state(qp, traj.update(0.0))
        vehicle = Multirotor(qp, initial_state=x0, control_abstraction="cmd_motor_speeds", aero=False)
        env = Environment(vehicle=vehicle, controller=irp.IndiController(qp, rate_hz=RATE_HZ, **kw), trajectory=traj, sim_rate=RATE_HZ)
        return np.asarray(env.run(t_final=0.5, terminate=False)["state"]["x"])

    np.random.seed(123)
    a = run()
    np.random.seed(456)  # another global state (RotorPy's Environment draws from it): no matter
    b = run()
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, run(seed=1))
    # The controller's own draws leave the global stream where it was.
    ctrl = irp.IndiController(qp, rate_hz=RATE_HZ)
    state = irp.reference_initial_state(qp, traj.update(0.0))
    np.random.seed(7)
    before = np.random.get_state()[1].copy()
    for k in range(3):
        ctrl.measurement(k / RATE_HZ, state)
    np.testing.assert_array_equal(np.random.get_state()[1], before)


def test_readme_rotorpy_comparison_table() -> None:
    """README "RotorPy" comparison (examples/rotorpy_compare.py's defaults: eq. (36) at k = 0.7,
    8 s, 500 Hz, aero and wind, seed 0): every cell of the results file's table
    (docs/results.json, which the README renders) within 5 %."""
    import pathlib

    from conftest import load_example

    from indiquad import results

    ex: Any = load_example("rotorpy_compare")
    entry = results.load(pathlib.Path(__file__).resolve().parents[1] / results.DEFAULT_FILE)["tables"]["rotorpy"]
    s = entry["setup"]
    assert (s["k_rad_s"], s["r_xy_m"], s["r_z_m"], s["t_final_s"], s["rate_hz"], s["seed"]) == (0.7, 1.5, 0.5, 8.0, 500.0, 0)
    assert [r["vehicle"] for r in entry["data"]] == ["px4_sihsim_quadx", "hummingbird"]
    traj = irp.as_rotorpy_trajectory(iq.trajectories.Lissajous(k=0.7, r_xy=1.5, r_z=0.5))
    for row in entry["data"]:
        name = row["vehicle"]
        qp = params(name)
        indi = ex.fly(qp, irp.IndiController(qp, rate_hz=500.0), traj, 8.0, 500.0, 0) * 100
        se3 = ex.fly(qp, SE3Control(qp), traj, 8.0, 500.0, 0) * 100
        assert indi == pytest.approx(row["indiquad_rms_cm"], rel=0.05), (name, indi)
        assert se3 == pytest.approx(row["se3_rms_cm"], rel=0.05), (name, se3)
        assert se3 / indi == pytest.approx(row["ratio"], rel=0.05), (name, se3 / indi)
