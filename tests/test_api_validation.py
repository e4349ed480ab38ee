"""Bad input gets a specific exception naming the argument; nothing half-built is left behind."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import indiquad as iq

G = iq.STANDARD_GRAVITY_M_S2


def hover_measurement(q: iq.Quadrotor) -> iq.Measurement:
    w = q.hover_speed_rad_s()
    return iq.Measurement(np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3), [0.0, 0.0, -G], [w] * 4)


@pytest.mark.parametrize(
    ("field", "value", "exc"),
    [
        ("mass_kg", -1.0, iq.NonPositiveParameterError),
        ("mass_kg", 0.0, iq.NonPositiveParameterError),
        ("mass_kg", float("nan"), iq.NonFiniteParameterError),
        ("l_x_m", 0.0, iq.NonPositiveParameterError),
        ("k_tau", -1e-6, iq.NonPositiveParameterError),
        ("j_rz_kg_m2", -1e-6, iq.NegativeParameterError),
        ("omega_min_rad_s", 5000.0, iq.BoundsOrderError),
        ("pwm_min", 2.0, iq.BoundsOrderError),
        ("pwm_poly", [0.0, -1e-3, 0.0], iq.NotMonotonicError),
        ("inertia_kg_m2", [[1e-2, 1e-3, 0], [0, 1e-2, 0], [0, 0, 1e-2]], iq.NotSymmetricError),
        ("inertia_kg_m2", np.diag([1e-2, -1e-2, 1e-2]), iq.NotPositiveDefiniteError),
        ("inertia_kg_m2", np.eye(2), iq.ShapeError),
        ("inertia_kg_m2", np.eye(3) * 1j, iq.ShapeError),
        ("mass_kg", "heavy", iq.ArgumentTypeError),
    ],
)
def test_quadrotor_rejects(field: str, value: object, exc: type[Exception]) -> None:
    q = iq.Quadrotor.default()
    with pytest.raises(exc) as info:
        dataclasses.replace(q, **{field: value})
    assert isinstance(info.value, iq.IndiquadError)
    assert field in str(info.value)
    assert info.value.param is not None and field in info.value.param


def test_parameter_errors_are_value_errors() -> None:
    with pytest.raises(ValueError):
        dataclasses.replace(iq.Quadrotor.default(), mass_kg=-1.0)


def test_controller_rejects_bad_configuration() -> None:
    q = iq.Quadrotor.default()
    with pytest.raises(iq.NonPositiveParameterError, match="rate_hz"):
        iq.Controller(q, rate_hz=0.0)
    with pytest.raises(iq.NonPositiveParameterError, match="rate_hz"):
        iq.Controller(q, rate_hz=-500.0)
    with pytest.raises(iq.AboveNyquistError, match="filter_cutoff_rad_s"):
        iq.Controller(q, rate_hz=100.0, filter_cutoff_rad_s=400.0)
    with pytest.raises(iq.OutOfRangeError, match="newton_max_iter"):
        iq.Controller(q, newton_max_iter=0)
    with pytest.raises(iq.ArgumentTypeError, match="quad"):
        iq.Controller({"mass_kg": 1.0})  # type: ignore[arg-type]
    with pytest.raises(iq.ArgumentTypeError, match="gains"):
        iq.Controller(q, gains="fast")  # type: ignore[arg-type]
    with pytest.raises(iq.NegativeParameterError, match="k_x"):
        dataclasses.replace(iq.Gains.default(), k_x=[-1.0, 1.0, 1.0])


@pytest.mark.parametrize("name", ["position", "velocity", "gyro", "accel", "motor_speeds", "rotation"])
def test_measurement_shapes(name: str) -> None:
    q = iq.Quadrotor.default()
    m = hover_measurement(q)
    with pytest.raises(iq.ShapeError, match=f"measurement.{name}"):
        dataclasses.replace(m, **{name: np.zeros(7)})
    with pytest.raises(iq.ShapeError, match=f"measurement.{name}"):
        dataclasses.replace(m, **{name: np.array(["a"] * getattr(m, name).size).reshape(getattr(m, name).shape)})


def test_rotation_must_be_orthonormal() -> None:
    m = hover_measurement(iq.Quadrotor.default())
    with pytest.raises(iq.NotOrthonormalError, match="rotation"):
        dataclasses.replace(m, rotation=np.eye(3) * 1.1)
    with pytest.raises(iq.NotOrthonormalError, match="rotation"):
        dataclasses.replace(m, rotation=np.diag([1.0, 1.0, -1.0]))


def test_quaternion_constructor_matches_rotation() -> None:
    ang = 0.7
    qwxyz = [np.cos(ang / 2), 0.0, 0.0, np.sin(ang / 2)]  # yaw by ang
    m = iq.Measurement.from_quaternion(np.zeros(3), np.zeros(3), qwxyz, np.zeros(3), [0, 0, -G], [1000.0] * 4, order="wxyz")
    expected = np.array([[np.cos(ang), -np.sin(ang), 0], [np.sin(ang), np.cos(ang), 0], [0, 0, 1]])
    np.testing.assert_allclose(m.rotation, expected, atol=1e-15)


def test_reference_must_be_finite() -> None:
    with pytest.raises(iq.NonFiniteParameterError, match="reference.jerk"):
        iq.FlatOutput(np.zeros(3), jerk=[0.0, np.nan, 0.0])
    with pytest.raises(iq.ShapeError, match="reference.position"):
        iq.FlatOutput(np.zeros(4))


def test_step_rejects_wrong_types() -> None:
    c = iq.Controller(iq.Quadrotor.default())
    with pytest.raises(iq.ArgumentTypeError, match="measurement"):
        c.step("not a measurement", iq.FlatOutput.hover())  # type: ignore[arg-type]
    with pytest.raises(iq.ArgumentTypeError, match="reference"):
        c.step(hover_measurement(iq.Quadrotor.default()), None)  # type: ignore[arg-type]


_any_float = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324]),
)


@settings(max_examples=150, deadline=None)
@given(
    pos=st.lists(_any_float, min_size=3, max_size=3),
    gyro=st.lists(_any_float, min_size=3, max_size=3),
    acc=st.lists(_any_float, min_size=3, max_size=3),
    mot=st.lists(_any_float, min_size=4, max_size=4),
    steps=st.integers(min_value=1, max_value=40),
)
def test_arbitrary_sensor_values_never_crash_or_emit_nan(
    pos: list[float], gyro: list[float], acc: list[float], mot: list[float], steps: int
) -> None:
    q = iq.Quadrotor.default()
    c = iq.Controller(q)
    m = iq.Measurement(pos, np.zeros(3), np.eye(3), gyro, acc, mot)
    for _ in range(steps):
        o = c.step(m, iq.FlatOutput.hover())
        assert np.all(np.isfinite(o.pwm)) and np.all((o.pwm >= q.pwm_min) & (o.pwm <= q.pwm_max))
        assert np.all(np.isfinite(o.motor_speed_cmd))
        assert np.isfinite(o.thrust_cmd) and np.all(np.isfinite(o.moment_cmd))
    if o.invalid_input:
        assert o.invalid_count == steps
        assert o.failsafe == (steps >= 25)


def test_step_with_measured_dt() -> None:
    q = iq.Quadrotor.default()
    m = hover_measurement(q)
    r = iq.FlatOutput.hover([0.0, 0.0, -0.1])  # 10 cm above: the integrator moves
    a, b = iq.Controller(q), iq.Controller(q)
    assert not a.step(m, r, dt_s=0.002).dt_rejected
    b.step(m, r, dt_s=0.004)
    assert b.motor_integrals[0] == pytest.approx(2 * a.motor_integrals[0], rel=1e-9)
    for bad in (0.0, -1.0, float("nan"), 5.0):
        o = iq.Controller(q).step(m, r, dt_s=bad)
        assert o.dt_rejected and np.all(np.isfinite(o.pwm))
    with pytest.raises(iq.ArgumentTypeError, match="dt_s"):
        iq.Controller(q).step(m, r, dt_s="2 ms")  # type: ignore[arg-type]


def test_every_exception_is_exported_at_the_top_level() -> None:
    import indiquad
    from indiquad import errors

    missing = [name for name in errors.__all__ if getattr(indiquad, name, None) is not getattr(errors, name)]
    assert not missing, missing
    assert set(errors.__all__) <= set(indiquad.__all__)


def test_lissajous_and_plant_replace_name_the_bad_argument() -> None:
    import indiquad

    with pytest.raises(indiquad.ArgumentTypeError) as e:
        indiquad.trajectories.Lissajous(k="a")
    assert e.value.param == "k" and "'a'" in str(e.value)
    with pytest.raises(indiquad.OutOfRangeError) as e2:
        indiquad.trajectories.Lissajous(k=0)
    assert e2.value.param == "k" and "(0, inf]" in str(e2.value)
    with pytest.raises(indiquad.ArgumentTypeError) as e3:
        indiquad.Plant.default().replace(mass_factr=0.9)
    assert e3.value.param == "mass_factr" and "mass_factor" in str(e3.value)
