"""Polynomial, min_snap and sampled trajectories (flying any path, not only the paper's), against closed forms
and independent constructions."""

from __future__ import annotations

import math
import pathlib
import pickle
import subprocess
import sys

import numpy as np
import pytest

import indiquad as iq
from indiquad.trajectories import Polynomial, from_samples, load_samples, min_snap

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"


def snap_cost(traj: Polynomial, n: int = 4000) -> float:
    """∫ ‖snap‖² dt by the trapezoid rule on the native evaluation."""
    ts = np.linspace(0.0, traj.lap_time_s, n)
    s2 = np.array([np.sum(traj.flat_output(float(t)).snap ** 2) for t in ts])
    return float(np.trapezoid(s2, ts)) if hasattr(np, "trapezoid") else float(np.trapz(s2, ts))


def hermite9(ends0: np.ndarray, ends1: np.ndarray, T: float) -> np.ndarray:
    """Degree-9 polynomial (ascending powers of τ) with p..p⁽⁴⁾ given at τ = 0 and τ = T."""
    a = np.zeros((10, 10))
    b = np.concatenate([ends0, ends1])
    for d in range(5):
        for k in range(d, 10):
            f = math.factorial(k) / math.factorial(k - d)
            a[d, k] = f * (0.0 ** (k - d) if k > d else 1.0)
            a[5 + d, k] = f * T ** (k - d)
    return np.linalg.solve(a, b)


def test_single_segment_is_the_nonic_smoothstep() -> None:
    """Rest to rest (velocity..snap zero) over [0, T]: 10 conditions fix the degree-9
    polynomial, p(s) = 126s⁵ − 420s⁶ + 540s⁷ − 315s⁸ + 70s⁹."""
    T = 2.0
    tr = min_snap([[0, 0, -1], [3, 0, -1]], durations=[T])
    for t in np.linspace(0, T, 11):
        s = t / T
        x = 3 * (126 * s**5 - 420 * s**6 + 540 * s**7 - 315 * s**8 + 70 * s**9)
        assert tr.flat_output(float(t)).position[0] == pytest.approx(x, abs=1e-9)


def test_min_snap_passes_waypoints_is_c4_and_rests_at_the_ends() -> None:
    w = np.array([[0, 0, -1], [2, 1, -1.5], [3, -1, -1], [0, -2, -2], [0, 0, -1.0]])
    tr = min_snap(w, durations=[1.2, 1.0, 1.5, 1.3], yaw=[0, 0.4, 0.8, 1.2, 0])
    for i, b in enumerate(tr.breaks):
        np.testing.assert_allclose(tr.flat_output(b).position, w[i], atol=1e-9)
    h = 1e-6
    for b in tr.breaks[1:-1]:
        lo, hi = tr.flat_output(b - h), tr.flat_output(b + h)
        for f in ("position", "velocity", "acceleration", "jerk", "snap"):
            assert np.max(np.abs(getattr(lo, f) - getattr(hi, f))) < 1e-3, f
    for t in (0.0, tr.lap_time_s):
        f = tr.flat_output(t)
        for name in ("velocity", "acceleration", "jerk", "snap"):
            assert np.max(np.abs(getattr(f, name))) < 1e-7, name
        assert abs(f.yaw_rate) < 1e-9


def test_min_snap_is_optimal_against_independent_alternatives() -> None:
    """Any C⁴ degree-9 alternative through the same waypoints (built here by Hermite
    interpolation of perturbed knot derivatives) has a larger ∫‖snap‖²."""
    w = np.array([[0.0, 0, -1], [2, 1, -1.5], [3, -1, -1], [0, 0, -1.0]])
    T = np.array([1.5, 1.2, 1.8])
    best = min_snap(w, durations=T)
    j_best = snap_cost(best)
    rng = np.random.default_rng(3)
    breaks = np.concatenate([[0.0], np.cumsum(T)])
    knots = [best.flat_output(float(b)) for b in breaks]

    def ends(f: iq.FlatOutput, axis: int) -> np.ndarray:
        return np.array([f.position[axis], f.velocity[axis], f.acceleration[axis], f.jerk[axis], f.snap[axis]])

    def build(knot_ends: list[list[np.ndarray]]) -> Polynomial:
        segs = [[hermite9(knot_ends[a][i], knot_ends[a][i + 1], float(T[i])).tolist() for a in range(3)] for i in range(len(T))]
        return Polynomial(breaks.tolist(), segs)

    own = [[ends(k, a) for k in knots] for a in range(3)]
    # The construction reproduces the optimum from its own knot derivatives ...
    assert snap_cost(build(own)) == pytest.approx(j_best, rel=1e-6)
    # ... and any change of the interior knots' derivatives (velocity..snap) costs more.
    for _ in range(5):
        pert = [[d.copy() for d in axis] for axis in own]
        for axis in pert:
            for i in range(1, len(T)):
                axis[i][1:] += rng.normal(0, 0.5, 4)
        assert snap_cost(build(pert)) > j_best * (1 + 1e-6)


def test_time_allocation_meets_the_speed_limit() -> None:
    w = np.array([[0, 0, -1], [4, 2, -1.5], [1, -3, -1.0], [0, 0, -1.0]])
    for v in (2.0, 5.0):
        tr = min_snap(w, speed_m_s=v)
        ts = np.linspace(0, tr.lap_time_s, 3000)
        peak = max(float(np.linalg.norm(tr.flat_output(float(t)).velocity)) for t in ts)
        assert peak == pytest.approx(v, rel=2e-3)


def test_polynomial_flies_with_the_gil_released_and_pickles() -> None:
    tr = min_snap([[0, 0, -1], [2, 0, -1.5], [0, 0, -1.0]], speed_m_s=3.0)
    assert pickle.loads(pickle.dumps(tr)) == tr
    f = iq.simulate(tr, seed=0)
    assert f.duration_s == pytest.approx(tr.lap_time_s)
    assert f.metrics.rms_pos_err_m < 0.03


def test_native_hover_flies_like_a_python_hover_and_pickles() -> None:
    class PyHover:  # the same reference, evaluated in Python (the GIL held every step)
        def flat_output(self, t: float) -> iq.FlatOutput:
            return iq.FlatOutput.hover([0.5, -0.2, -1.0], 0.3)

    h = iq.trajectories.Hover([0.5, -0.2, -1.0], 0.3)
    assert pickle.loads(pickle.dumps(h)) == h and h != iq.trajectories.Hover([0.5, -0.2, -1.0])
    assert h.lap_time_s is None and h.yaw == 0.3 and np.array_equal(h.position, [0.5, -0.2, -1.0])
    a = iq.simulate(h, duration_s=1.0, seed=4)
    b = iq.simulate(PyHover(), duration_s=1.0, seed=4)
    assert np.array_equal(a.position_m, b.position_m) and np.array_equal(a.cmd_pwm, b.cmd_pwm)
    (m,) = iq.simulate_many([{"trajectory": h, "duration_s": 1.0, "seed": 4}], metrics_only=True)
    assert m == a.metrics


@pytest.mark.parametrize(
    ("args", "param", "error"),
    [(([0.0, float("nan"), 0.0],), "position", iq.ParameterError),
     (([0.0, 0.0, 0.0], float("inf")), "yaw", iq.ParameterError),
     (([0.0, 0.0],), "position", iq.ShapeError),
     (([0.0, 0.0, 0.0], "north"), "yaw", iq.errors.ArgumentTypeError)],
)
def test_native_hover_rejects_bad_input(args: tuple, param: str, error: type) -> None:
    with pytest.raises(error) as e:
        iq.trajectories.Hover(*args)
    assert e.value.param == param


def test_polynomial_rejects_bad_input() -> None:
    with pytest.raises(iq.errors.DiscontinuousTrajectoryError):
        Polynomial([0.0, 1.0, 2.0], [[[0.0, 1.0], [0.0], [0.0]], [[0.5, 1.0], [0.0], [0.0]]])
    with pytest.raises(iq.IndiquadError):
        Polynomial([0.0, 0.0], [[[0.0], [0.0], [0.0]]])
    with pytest.raises(iq.ShapeError):
        Polynomial([0.0, 1.0], [[[0.0], [0.0]]])
    with pytest.raises(iq.ShapeError):
        min_snap([[0, 0, 0]])
    with pytest.raises(iq.ParameterError):
        min_snap([[0, 0, 0], [1, 0, 0]], durations=[-1.0])


def test_from_samples_smooths_noisy_data_and_refuses_infeasible() -> None:
    rng = np.random.default_rng(1)
    t = np.linspace(0, 6, 301)
    w = 2 * np.pi / 6
    ramp = np.sin(np.pi * t / 6) ** 4  # at rest at both ends
    truth = np.stack([np.sin(w * t) * ramp, (1 - np.cos(w * t)) * ramp, -1.0 + 0 * t], axis=1)
    noisy = truth + rng.normal(0, 0.003, truth.shape)
    tr = from_samples(t, noisy, knot_spacing_s=0.3)
    err = [np.linalg.norm(tr.flat_output(float(ti)).position - x) for ti, x in zip(t, truth)]
    assert max(err) < 0.02
    with pytest.raises(iq.errors.InfeasibleTrajectoryError) as e:
        from_samples(t / 8, truth * 3)  # 24× the acceleration
    assert e.value.peak is not None and e.value.peak > (e.value.limit or 0)
    with pytest.raises(iq.ParameterError, match="t"):
        from_samples(t[::-1], truth)
    with pytest.raises(iq.ShapeError, match="position"):
        from_samples(t, truth[:, :2])


def test_load_samples_csv_and_npz(tmp_path: pathlib.Path) -> None:
    t = np.linspace(0, 4, 81)
    x = np.sin(np.pi * t / 4) ** 4
    pos = np.stack([x, 0 * t, -1 + 0 * t], axis=1)
    np.savez(tmp_path / "a.npz", t=t, position=pos)
    np.savetxt(tmp_path / "a.csv", np.column_stack([t, pos]), delimiter=",", header="t,x,y,z", comments="")
    a, b = load_samples(tmp_path / "a.npz"), load_samples(tmp_path / "a.csv")
    for ti in (0.5, 2.0, 3.3):
        np.testing.assert_allclose(a.flat_output(ti).position, b.flat_output(ti).position, atol=1e-9)
    (tmp_path / "bad.csv").write_text("time,x\n0,1\n1,2\n")
    with pytest.raises(iq.ShapeError, match="missing columns"):
        load_samples(tmp_path / "bad.csv")


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py") if "rotorpy" not in p.name))
def test_examples_run(script: str) -> None:
    r = subprocess.run([sys.executable, str(EXAMPLES / script)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "RMS" in r.stdout
