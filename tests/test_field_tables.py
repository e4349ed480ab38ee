"""Field lists with one source: the flight-log columns (``indi_sim::flight_columns!``), the
ControlOutput fields (the table in ``indi-py/src/controller.rs``) and the Table II rows; the
Python declarations that type them are checked against the native lists here."""

from __future__ import annotations

import dataclasses
import typing

import numpy as np

import indiquad as iq
from indiquad import _core, paper
from indiquad.simulation import Flight

META = ("controller_rate_hz", "plant_rate_hz", "duration_s", "seed")


def test_flight_columns_are_the_logs_and_the_python_declarations() -> None:
    f = iq.simulate(iq.trajectories.Lissajous(k=0.9), plant=iq.Plant.ideal(), duration_s=0.05)
    n = len(f.time_s)
    assert tuple(f.arrays()) == _core.FLIGHT_COLUMNS
    declared = [k for k in typing.get_type_hints(Flight) if k not in META and k != "metrics"]
    assert tuple(declared) == _core.FLIGHT_COLUMNS
    for name in _core.FLIGHT_COLUMNS:
        a = getattr(f, name)
        assert a.shape[0] == n, name
        if name.startswith("status_") and a.dtype != np.bool_:
            assert a.dtype == np.int64, name
    for name in META:
        assert hasattr(f, name)


def test_control_output_fields_are_its_getters_and_to_dict() -> None:
    c = iq.Controller(iq.Quadrotor.default())
    quad = c.quad
    m = iq.Measurement(np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3), [0, 0, -9.80665], np.full(4, quad.hover_speed_rad_s()))
    out = c.step(m, iq.FlatOutput.hover())
    fields = iq.ControlOutput.FIELDS
    assert isinstance(fields, tuple) and len(fields) == len(set(fields)) == 33
    assert tuple(out.to_dict()) == fields
    getters = {n for n, v in vars(iq.ControlOutput).items() if not n.startswith("_") and n != "FIELDS" and not callable(v)}
    assert getters == set(fields) | {"saturated", "invalid_input"}
    for name in fields:
        np.testing.assert_array_equal(out.to_dict()[name], getattr(out, name))
    assert out.saturated == (out.saturated_motors != 0) and out.invalid_input == (out.invalid_inputs != 0)
    assert isinstance(out.thrust_cmd, float) and isinstance(out.failsafe, bool) and isinstance(out.newton_iterations, int)
    assert out.pwm.dtype == np.float64 and out.pwm.shape == (4,) and out.moment_cmd.shape == (3,)


def test_table2_columns_are_the_metrics_rows() -> None:
    """A Table II column is (k, ψ̇) and the Metrics rows, position errors in cm as printed."""
    assert tuple(fl.name for fl in dataclasses.fields(iq.Metrics)) == _core.METRICS_FIELDS
    metric = [name.replace("_pos_err_m", "_pos_err_cm") for name in _core.METRICS_FIELDS]
    assert [fl.name for fl in dataclasses.fields(paper.Table2Column)] == ["k_rad_s", "yaw_rate_rad_s", *metric]
