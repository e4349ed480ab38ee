"""Basic properties of the indiquad controller: hover, wrench inversion, filter, errors, NaN."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from reference.indi_reference import ReferenceButterworth2, build_g1, build_g2

G = 9.80665


def _indiquad():
    return pytest.importorskip("indiquad")


def hover_measurement(iq, quad, position=(0.0, 0.0, 0.0)):
    w_h = math.sqrt(quad.mass_kg * G / (4.0 * quad.k_tau))
    return iq.Measurement(position=np.array(position, float), velocity=np.zeros(3),
                          rotation=np.eye(3), gyro=np.zeros(3), accel=np.array([0.0, 0.0, -G]),
                          motor_speeds=np.full(4, w_h))


def hover_reference(iq, position=(0.0, 0.0, 0.0), yaw=0.0):
    z = np.zeros(3)
    return iq.FlatOutput(position=np.array(position, float), velocity=z, acceleration=z, jerk=z,
                         snap=z, yaw=yaw, yaw_rate=0.0, yaw_acc=0.0)


def pwm_poly(quad, w):
    c0, c1, c2 = np.asarray(quad.pwm_poly, float)
    return c0 + c1 * w + c2 * w * w


# --------------------------------------------------------------------------------------------
# Hover
# --------------------------------------------------------------------------------------------
def test_hover_zero_error():
    iq = _indiquad()
    quad = iq.Quadrotor.default()
    w_h = math.sqrt(quad.mass_kg * G / (4.0 * quad.k_tau))
    assert quad.omega_min_rad_s < w_h < quad.omega_max_rad_s
    ctrl = iq.Controller(quad, iq.Gains.default(), 500.0)
    p = (1.0, -2.0, -1.5)
    meas, ref = hover_measurement(iq, quad, p), hover_reference(iq, p)
    for _ in range(20):
        out = ctrl.step(meas, ref)
        assert abs(out.thrust_cmd - (-quad.mass_kg * G)) <= 1e-9
        np.testing.assert_allclose(out.moment_cmd, 0.0, atol=1e-9)
        np.testing.assert_allclose(out.motor_speed_cmd, w_h, rtol=1e-9)
        np.testing.assert_allclose(out.pwm, pwm_poly(quad, w_h), rtol=0, atol=1e-9)
        np.testing.assert_allclose(out.accel_cmd, 0.0, atol=1e-9)
        np.testing.assert_allclose(out.attitude_cmd, 0.0, atol=1e-12)
        np.testing.assert_allclose(out.angular_accel_cmd, 0.0, atol=1e-9)
        np.testing.assert_allclose(out.f_ext_est, 0.0, atol=1e-9)
        np.testing.assert_allclose(out.mu_ext_est, 0.0, atol=1e-9)
        assert out.newton_converged
        assert out.saturated_motors == 0 and out.pwm_saturated == 0
        assert out.allocation_priority == 0
        assert out.invalid_inputs == 0 and out.invalid_count == 0 and not out.failsafe


# --------------------------------------------------------------------------------------------
# Wrench inversion round trip: omega -> eq. (5)/(34) -> inversion -> omega
# --------------------------------------------------------------------------------------------
def test_invert_wrench_round_trip():
    iq = _indiquad()
    if not hasattr(iq, "invert_wrench"):
        pytest.skip("indiquad.invert_wrench not available")
    quad = iq.Quadrotor.default()
    G1, G2 = build_g1(quad), build_g2(quad)
    dt = 1.0 / 500.0
    rng = np.random.default_rng(5)
    lo, hi = quad.omega_min_rad_s, quad.omega_max_rad_s
    for _ in range(50):
        w = rng.uniform(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo), 4)
        w_f = np.clip(w + rng.normal(0.0, 0.02 * (hi - lo), 4), lo, hi)
        wrench = G1 @ (w * w) + G2 @ (w - w_f) / dt  # eq. (34) (= eq. (5) with w_dot by FD)
        for prioritize in (True, False):
            res = iq.invert_wrench(quad, wrench[:3], float(wrench[3]), w_f, dt, prioritize=prioritize)
            np.testing.assert_allclose(np.asarray(res.omega_c, float), w, rtol=1e-8)
            # an exactly reachable command is never reduced by the saturation priority
            assert res.converged and res.saturated_motors == 0 and res.allocation_priority == 0


def test_round_trip_through_controller_step():
    """Hover with a tilted, yawed vehicle: thrust and moment commands are reproduced by the
    commanded speeds through eq. (34) whenever Newton converged and nothing saturated."""
    iq = _indiquad()
    quad = iq.Quadrotor.default()
    G1, G2 = build_g1(quad), build_g2(quad)
    ctrl = iq.Controller(quad, iq.Gains.default(), 500.0)
    rng = np.random.default_rng(11)
    w_h = math.sqrt(quad.mass_kg * G / (4.0 * quad.k_tau))
    checked = 0
    for _ in range(200):
        c, s = math.cos(0.05), math.sin(0.05)
        meas = iq.Measurement(position=rng.normal(0, 0.02, 3), velocity=rng.normal(0, 0.02, 3),
                              rotation=np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                              gyro=rng.normal(0, 0.05, 3), accel=np.array([0, 0, -G]) + rng.normal(0, 0.1, 3),
                              motor_speeds=w_h + rng.normal(0, 5.0, 4))
        out = ctrl.step(meas, hover_reference(iq))
        # (a command reduced by the saturation priority is not reproduced, whether or not the
        # result touches a bound)
        if out.newton_converged and out.saturated_motors == 0 and out.allocation_priority == 0:
            checked += 1
            # omega_f is not an output; the residual check is the scaled |F| reported
            scale = np.abs(G1).sum(axis=1) * quad.omega_max_rad_s ** 2
            assert out.newton_residual < 1e-10
            w_c = np.asarray(out.motor_speed_cmd)
            # the G1 part alone reproduces T_c (row 4 of G2 is zero) and mu_x, mu_y
            wrench = G1 @ (w_c * w_c)
            assert abs(wrench[3] - out.thrust_cmd) <= 1e-10 * scale[3]
            np.testing.assert_allclose(wrench[:2], np.asarray(out.moment_cmd)[:2], rtol=0,
                                       atol=1e-10 * scale[0])
    assert checked > 100
    assert G2[3].tolist() == [0.0, 0.0, 0.0, 0.0]


# --------------------------------------------------------------------------------------------
# Butterworth-2 filter
# --------------------------------------------------------------------------------------------
FS = 500.0
WC = 188.5


def analytic_response(w, wc, fs):
    """Digital Butterworth-2 (bilinear transform, prewarped at wc) and its derivative output at
    angular frequency w: H(s~) and s~ H(s~) with s~ = (2/dt)(z-1)/(z+1), z = exp(j w dt)."""
    dt = 1.0 / fs
    wp = (2.0 / dt) * math.tan(wc * dt / 2.0)
    z = np.exp(1j * w * dt)
    s = (2.0 / dt) * (z - 1.0) / (z + 1.0)
    H = wp * wp / (s * s + math.sqrt(2.0) * wp * s + wp * wp)
    return H, s * H


def _filters():
    """(name, factory) pairs: the numpy reference always, indiquad.Butterworth2 if present."""
    out = [("reference", lambda wc, fs: _RefScalar(wc, fs))]
    try:
        import indiquad as iq  # noqa: F401
    except ImportError:
        return out
    if hasattr(iq, "Butterworth2"):
        out.append(("indiquad", lambda wc, fs: iq.Butterworth2(wc, fs)))
    return out


class _RefScalar:
    def __init__(self, wc, fs):
        self.f = ReferenceButterworth2(wc, fs, 1)

    def step(self, u):
        y, yd = self.f.step([u])
        return float(y[0]), float(yd[0])

    def reset(self):
        self.f.reset()


def run_filter(filt, u):
    ys, yds = [], []
    for uk in u:
        y, yd = filt.step(float(uk))
        ys.append(float(y))
        yds.append(float(yd))
    return np.array(ys), np.array(yds)


def test_indiquad_filter_exists():
    iq = _indiquad()
    assert hasattr(iq, "Butterworth2")


@pytest.mark.parametrize("name,factory", _filters(), ids=lambda v: v if isinstance(v, str) else "")
@pytest.mark.parametrize("w", [5.0, 50.0, 120.0, WC, 400.0, 1000.0, 1500.0])
def test_filter_frequency_response(name, factory, w):
    filt = factory(WC, FS)
    dt = 1.0 / FS
    n = 3000
    k = np.arange(n)
    phase0 = 0.3
    u = np.sin(w * k * dt + phase0)
    y, yd = run_filter(filt, u)
    H, Hd = analytic_response(w, WC, FS)
    tail = slice(n - 400, n)  # transients decay like exp(-wc t / sqrt 2): gone after 1 s
    t = k * dt
    y_exp = abs(H) * np.sin(w * t + phase0 + np.angle(H))
    yd_exp = abs(Hd) * np.sin(w * t + phase0 + np.angle(Hd))
    np.testing.assert_allclose(y[tail], y_exp[tail], rtol=0, atol=1e-9 * max(1.0, abs(H)))
    np.testing.assert_allclose(yd[tail], yd_exp[tail], rtol=0, atol=1e-9 * max(1.0, abs(Hd)))
    if w == WC:  # prewarping: exactly -3 dB at the cutoff
        assert abs(abs(H) - 1.0 / math.sqrt(2.0)) < 1e-12


@pytest.mark.parametrize("name,factory", _filters(), ids=lambda v: v if isinstance(v, str) else "")
def test_filter_derivative_output(name, factory):
    filt = factory(WC, FS)
    dt = 1.0 / FS
    rng = np.random.default_rng(1)
    # random input: trapezoid identity exact
    u = np.cumsum(rng.normal(0.0, 1.0, 600))
    y, yd = run_filter(filt, u)
    lhs = np.diff(y) / dt
    rhs = 0.5 * (yd[1:] + yd[:-1])
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-9 * np.max(np.abs(yd)))
    # smooth input: derivative output ~ central difference of y
    filt.reset()
    t = np.arange(2000) * dt
    u = np.sin(7.0 * t) + 0.5 * np.cos(23.0 * t)
    y, yd = run_filter(filt, u)
    cd = (y[2:] - y[:-2]) / (2 * dt)
    # By the trapezoid identity cd[k] = (yd[k-1] + 2 yd[k] + yd[k+1]) / 4, so
    # |cd - yd| ~ dt^2/4 |y'''| <= dt^2/4 (7^3 + 0.5 * 23^3) ~ 6.4e-3 (|H| <= 1 here).
    bound = dt * dt / 4.0 * (7.0**3 + 0.5 * 23.0**3)
    np.testing.assert_allclose(cd[500:], yd[1:-1][500:], rtol=0, atol=1.1 * bound)
    assert np.max(np.abs(cd[500:] - yd[1:-1][500:])) > 0.3 * bound  # the estimate is tight
    # initialisation at rest on the first sample; reset restores it
    filt.reset()
    y0, yd0 = filt.step(3.25)
    assert abs(float(y0) - 3.25) < 1e-12 and abs(float(yd0)) < 1e-9
    y1, yd1 = filt.step(3.25)
    assert abs(float(y1) - 3.25) < 1e-12 and abs(float(yd1)) < 1e-9


# --------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------
def test_exception_hierarchy():
    iq = _indiquad()
    assert issubclass(iq.ShapeError, iq.IndiquadError)
    assert issubclass(iq.ParameterError, iq.IndiquadError)
    assert issubclass(iq.ShapeError, ValueError)
    assert issubclass(iq.ParameterError, ValueError)


MEAS_OK = dict(position=np.zeros(3), velocity=np.zeros(3), rotation=np.eye(3), gyro=np.zeros(3),
               accel=np.array([0.0, 0.0, -G]), motor_speeds=np.full(4, 1000.0))
REF_OK = dict(position=np.zeros(3), velocity=np.zeros(3), acceleration=np.zeros(3),
              jerk=np.zeros(3), snap=np.zeros(3), yaw=0.0, yaw_rate=0.0, yaw_acc=0.0)


@pytest.mark.parametrize("field,bad", [
    ("position", np.zeros(2)), ("velocity", np.zeros(4)), ("rotation", np.eye(4)),
    ("rotation", np.zeros(9)), ("gyro", np.zeros((3, 1, 2))), ("accel", np.zeros(2)),
    ("motor_speeds", np.zeros(3)),
])
def test_measurement_shape_errors(field, bad):
    iq = _indiquad()
    kw = dict(MEAS_OK, **{field: bad})
    with pytest.raises(iq.ShapeError) as ei:
        iq.Measurement(**kw)
    assert field in str(ei.value)


@pytest.mark.parametrize("field,bad", [
    ("position", np.zeros(2)), ("velocity", np.zeros(4)), ("acceleration", np.zeros((3, 3))),
    ("jerk", np.zeros(1)), ("snap", np.zeros(5)),
])
def test_flat_output_shape_errors(field, bad):
    iq = _indiquad()
    kw = dict(REF_OK, **{field: bad})
    with pytest.raises(iq.ShapeError) as ei:
        iq.FlatOutput(**kw)
    assert field in str(ei.value)


def test_quaternion_shape_error():
    iq = _indiquad()
    with pytest.raises(iq.ShapeError) as ei:
        iq.Measurement.from_quaternion(np.zeros(3), np.zeros(3), np.array([1.0, 0.0, 0.0]),
                                       np.zeros(3), np.array([0.0, 0.0, -G]), np.full(4, 1000.0), order="wxyz")
    assert "quaternion" in str(ei.value)


def test_from_quaternion_matches_rotation():
    iq = _indiquad()
    half = 0.3
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    qwxyz = np.concatenate([[math.cos(half)], math.sin(half) * axis])
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + math.sin(2 * half) * K + (1 - math.cos(2 * half)) * K @ K
    m = iq.Measurement.from_quaternion(np.zeros(3), np.zeros(3), qwxyz, np.zeros(3),
                                       np.array([0.0, 0.0, -G]), np.full(4, 1000.0), order="wxyz")
    np.testing.assert_allclose(np.asarray(m.rotation), R, atol=1e-12)
    # The same attitude, scalar last (scipy, RotorPy).
    m2 = iq.Measurement.from_quaternion(np.zeros(3), np.zeros(3), np.roll(qwxyz, -1), np.zeros(3),
                                        np.array([0.0, 0.0, -G]), np.full(4, 1000.0), order="xyzw")
    np.testing.assert_allclose(np.asarray(m2.rotation), R, atol=1e-12)
    # No default order: a quaternion is never read silently in the wrong one.
    with pytest.raises(TypeError, match="order"):
        iq.Measurement.from_quaternion(np.zeros(3), np.zeros(3), qwxyz, np.zeros(3),
                                       np.array([0.0, 0.0, -G]), np.full(4, 1000.0))
    with pytest.raises(iq.OutOfRangeError, match="order"):
        iq.Measurement.from_quaternion(np.zeros(3), np.zeros(3), qwxyz, np.zeros(3),
                                       np.array([0.0, 0.0, -G]), np.full(4, 1000.0), order="zyx")


@pytest.mark.parametrize("field,value", [
    ("mass_kg", -1.0), ("mass_kg", 0.0), ("k_tau", -1e-6), ("l_x_m", -0.1),
    ("omega_max_rad_s", 0.0),
])
def test_bad_vehicle_parameters(field, value):
    iq = _indiquad()
    with pytest.raises(iq.ParameterError) as ei:
        q = dataclasses.replace(iq.Quadrotor.default(), **{field: value})
        iq.Controller(q, iq.Gains.default(), 500.0)
    assert field in str(ei.value)


@pytest.mark.parametrize("rate", [0.0, -500.0, float("nan")])
def test_bad_rate(rate):
    iq = _indiquad()
    with pytest.raises(iq.ParameterError) as ei:
        iq.Controller(iq.Quadrotor.default(), iq.Gains.default(), rate)
    assert "rate_hz" in str(ei.value)


def test_cutoff_above_nyquist():
    iq = _indiquad()
    nyquist_rad_s = math.pi * 500.0
    with pytest.raises(iq.ParameterError) as ei:
        iq.Controller(iq.Quadrotor.default(), iq.Gains.default(), 500.0,
                      filter_cutoff_rad_s=1.01 * nyquist_rad_s)
    assert "cutoff" in str(ei.value)
    if hasattr(iq, "Butterworth2"):
        with pytest.raises(iq.ParameterError) as ei:
            iq.Butterworth2(1.01 * nyquist_rad_s, 500.0)
        assert "cutoff" in str(ei.value)
        with pytest.raises(iq.ParameterError) as ei:
            iq.Butterworth2(100.0, 0.0)
        assert "rate_hz" in str(ei.value)


# --------------------------------------------------------------------------------------------
# NaN in a sensor channel
# --------------------------------------------------------------------------------------------
CHANNEL_BITS = {"position": 0, "velocity": 1, "rotation": 2, "gyro": 3, "accel": 4,
                "motor_speeds": 5}


@pytest.mark.parametrize("channel", list(CHANNEL_BITS) + ["reference"])
def test_nan_channel_is_held_and_flagged(channel):
    iq = _indiquad()
    quad = iq.Quadrotor.default()
    ctrl = iq.Controller(quad, iq.Gains.default(), 500.0)
    good_meas = hover_measurement(iq, quad)
    good_ref = hover_reference(iq)
    ctrl.step(good_meas, good_ref)
    meas_kw = {k: np.array(getattr(good_meas, k), float) for k in CHANNEL_BITS}
    ref_kw = dict(REF_OK)
    if channel == "reference":
        # The Python FlatOutput refuses non-finite values at construction (its documented
        # contract), so the core's reference-channel validation (bit 6) is unreachable from
        # Python: a NaN reference is a ParameterError naming the field.
        ref_kw["jerk"] = np.array([0.0, np.nan, 0.0])
        with pytest.raises(iq.ParameterError) as ei:
            iq.FlatOutput(**ref_kw)
        assert "jerk" in str(ei.value)
        return
    meas_kw[channel].flat[1] = np.nan
    bit = CHANNEL_BITS[channel]
    meas = iq.Measurement(**meas_kw)  # must not raise
    ref = iq.FlatOutput(**ref_kw)
    for i in range(5):
        out = ctrl.step(meas, ref)
        assert out.invalid_inputs == 1 << bit
        assert out.invalid_count == i + 1
        assert not out.failsafe
        for name in ("pwm", "motor_speed_cmd", "moment_cmd", "accel_cmd", "attitude_cmd",
                     "angular_accel_cmd", "xi_ref_dot", "xi_ref_ddot"):
            assert np.all(np.isfinite(np.asarray(getattr(out, name), float))), name
        assert math.isfinite(out.thrust_cmd)
        assert np.all(np.asarray(out.pwm) >= quad.pwm_min) and np.all(np.asarray(out.pwm) <= quad.pwm_max)
        # held values equal the hover values: the command is still hover
        np.testing.assert_allclose(out.moment_cmd, 0.0, atol=1e-9)
        assert abs(out.thrust_cmd + quad.mass_kg * G) < 1e-9
    out = ctrl.step(good_meas, good_ref)
    assert out.invalid_inputs == 0 and out.invalid_count == 0


def test_failsafe_after_max_invalid_steps():
    iq = _indiquad()
    quad = iq.Quadrotor.default()
    ctrl = iq.Controller(quad, iq.Gains.default(), 500.0, max_invalid_steps=25)
    w_h = math.sqrt(quad.mass_kg * G / (4.0 * quad.k_tau))
    meas_kw = dict(MEAS_OK, gyro=np.array([np.nan, 0.0, 0.0]))
    bad = iq.Measurement(**meas_kw)
    ref = hover_reference(iq)
    for i in range(30):
        out = ctrl.step(bad, ref)
        assert out.failsafe == (i + 1 >= 25)
        if out.failsafe:
            np.testing.assert_allclose(out.motor_speed_cmd, w_h, rtol=1e-12)
            assert np.all(np.isfinite(np.asarray(out.pwm)))
            # eq. (34) is not solved in failsafe (doc, "Input validation")
            assert out.newton_iterations == 0 and out.newton_residual == 0.0
            assert not out.newton_converged
            assert out.saturated_motors == 0 and out.allocation_priority == 0
    out = ctrl.step(hover_measurement(iq, quad), ref)
    assert not out.failsafe and out.invalid_count == 0
