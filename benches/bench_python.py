"""Python-side benchmark of indiquad: prints ONE table, every figure measured in this run.

    python benches/bench_python.py            # full run (~1 min, most of it RotorPy)
    python benches/bench_python.py --quick    # shorter flights and fewer repetitions

Rows:
  (a) one controller step through the bindings (``indiquad.Controller.step`` and the raw
      ``indiquad._core.Controller.step``) vs the plain-numpy reference controller of
      ``tests/reference/indi_reference.py`` on the same recorded flight inputs, with their
      largest disagreement;
  (b) closed-loop simulation speed (simulated s per wall s) of ``indiquad.simulate`` in the
      default realistic plant (1 kHz plant, 500 Hz controller, all sensors) flying eq. (36)
      with k = 0.9 as the native ``Lissajous``, as a Python-defined trajectory, and RotorPy 3's
      simulator flying the same trajectory (z-up) with its own SE3 controller at 1 kHz;
  (c) ``indiquad.simulate_many`` on 2 workers vs 1;
  (d) a user-written loop over arrays: building ``Measurement`` + ``FlatOutput`` and calling
      ``step``, vs ``Controller.step_arrays`` on the same arrays (target ≤ 10 µs per step).

Timings are the best of several repetitions (the machine may be shared). RotorPy is a
benchmark-only dependency (``pip install rotorpy``); without it its row says why it is
skipped.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

import indiquad
from indiquad.trajectories import Lissajous

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from reference.indi_reference import (  # noqa: E402
    ReferenceController,
    eq36_derivative,
    eq36_flat_output,
    rotation_from_euler,
)

K = 0.9


def best_of(n, fn):
    """Smallest wall time of n calls of fn (and fn's last result)."""
    best, out = math.inf, None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


# --------------------------------------------------------------------------------------------
# (a) controller step
# --------------------------------------------------------------------------------------------
def recorded_inputs(n_steps):
    """(Measurement, FlatOutput) of the first n_steps controller steps of a realistic flight."""
    traj = Lissajous(K)
    f = indiquad.simulate(traj, duration_s=n_steps / 500.0, seed=1)
    seq = []
    for i, t in enumerate(f.time_s):
        m = indiquad.Measurement(
            position=f.meas_position_m[i],
            velocity=f.meas_velocity_m_s[i],
            rotation=rotation_from_euler(*f.meas_euler_rad[i]),
            gyro=f.meas_gyro_rad_s[i],
            accel=f.meas_accel_m_s2[i],
            motor_speeds=f.meas_motor_speed_rad_s[i],
        )
        seq.append((m, traj.flat_output(float(t))))
    return seq


def bench_controller(n_steps, reps):
    quad = indiquad.Quadrotor.default()
    gains = indiquad.Gains.default(quad)
    seq = recorded_inputs(n_steps)
    ctrl = indiquad.Controller(quad, gains)
    native = indiquad._core.Controller(quad, gains, 500.0, indiquad.ControllerOptions().to_native())
    ref = ReferenceController(quad, gains)

    def run(step, reset):
        def go():
            reset()
            return [step(m, r) for m, r in seq]

        return go

    t_py, outs = best_of(reps, run(ctrl.step, ctrl.reset))
    t_raw, _ = best_of(reps, run(native.step, native.reset))
    t_ref, ref_outs = best_of(max(1, reps // 2), run(ref.step, ref.reset))
    dev = max(
        max(float(np.max(np.abs(np.asarray(o.pwm) - np.asarray(e["pwm"])))) for o, e in zip(outs, ref_outs)),
        max(
            float(np.max(np.abs(np.asarray(o.motor_speed_cmd) - np.asarray(e["motor_speed_cmd"])) / quad.omega_max_rad_s))
            for o, e in zip(outs, ref_outs)
        ),
    )
    n = len(seq)
    return t_py / n, t_raw / n, t_ref / n, dev


def bench_user_loop(n_steps, reps):
    """A user-written loop over arrays (what a plant hands over each step): building the
    Measurement and FlatOutput dataclasses and calling step, against step_arrays on the same
    arrays. Returns (dataclass loop, step_arrays loop) seconds per step and their largest PWM
    disagreement."""
    quad = indiquad.Quadrotor.default()
    seq = recorded_inputs(n_steps)
    arrays = [
        (m.position, m.velocity, m.rotation, m.gyro, m.accel, m.motor_speeds,
         r.position, r.velocity, r.acceleration, r.jerk, r.snap, r.yaw, r.yaw_rate, r.yaw_acc)
        for m, r in seq
    ]
    a, b = indiquad.Controller(quad), indiquad.Controller(quad)

    def dataclasses():
        a.reset()
        return [
            a.step(indiquad.Measurement(*x[:6]), indiquad.FlatOutput(*x[6:]))
            for x in arrays
        ]

    def fast():
        b.reset()
        return [b.step_arrays(*x) for x in arrays]

    t_dc, o1 = best_of(reps, dataclasses)
    t_fast, o2 = best_of(reps, fast)
    dev = max(float(np.max(np.abs(np.asarray(p.pwm) - np.asarray(q.pwm)))) for p, q in zip(o1, o2))
    return t_dc / len(arrays), t_fast / len(arrays), dev


# --------------------------------------------------------------------------------------------
# (b) closed-loop simulation speed
# --------------------------------------------------------------------------------------------
class PyEq36:
    """Eq. (36) written in Python (the numpy reference's formulas): ``flat_output(t)``."""

    def __init__(self, k, yaw_rate=0.0):
        self.k, self.yaw_rate = k, yaw_rate
        self.lap_time_s = 6.0 * math.pi / k

    def flat_output(self, t):
        return indiquad.FlatOutput(**eq36_flat_output(t, self.k, self.yaw_rate))


class RotorPyEq36:
    """Eq. (36) for RotorPy, whose world frame is z up: indiquad's z-down inertial frame turned
    by π about x, i.e. (x, y, z) → (x, −y, −z) for the position and every derivative (yaw
    ψ → −ψ; zero here). ``update(t)`` returns RotorPy's flat-output dict."""

    FLIP = np.array([1.0, -1.0, -1.0])

    def __init__(self, k):
        self.k = k

    def update(self, t):
        d = [self.FLIP * eq36_derivative(t, self.k, n) for n in range(5)]
        return {
            "x": d[0], "x_dot": d[1], "x_ddot": d[2], "x_dddot": d[3], "x_ddddot": d[4],
            "yaw": 0.0, "yaw_dot": 0.0, "yaw_ddot": 0.0,
        }


def bench_native(duration, reps):
    t, f = best_of(reps, lambda: indiquad.simulate(Lissajous(K), duration_s=duration, seed=0))
    return duration / t, f.metrics.rms_pos_err_m


def bench_native_metrics_only(duration, reps):
    """The same flight without turning its log into numpy arrays (one core)."""
    sc = [dict(trajectory=Lissajous(K), duration_s=duration, seed=0)]
    t, _ = best_of(reps, lambda: indiquad.simulate_many(sc, workers=1, metrics_only=True))
    return duration / t


class TimedPyEq36(PyEq36):
    """PyEq36 that also adds up the wall time spent inside its own ``flat_output``."""

    def __init__(self, k, yaw_rate=0.0):
        super().__init__(k, yaw_rate)
        self.calls, self.inside_s = 0, 0.0

    def flat_output(self, t):
        t0 = time.perf_counter()
        out = super().flat_output(t)
        self.inside_s += time.perf_counter() - t0
        self.calls += 1
        return out


def bench_python_traj(duration, reps):
    """(sim s per wall s, RMS error, share of the wall time inside the trajectory's Python
    flat_output, its calls per flight) of the fastest of ``reps`` flights."""
    best = (math.inf, None, None)
    for _ in range(reps):
        tr = TimedPyEq36(K)
        t0 = time.perf_counter()
        f = indiquad.simulate(tr, duration_s=duration, seed=0)
        wall = time.perf_counter() - t0
        if wall < best[0]:
            best = (wall, f, tr)
    wall, f, tr = best
    return duration / wall, f.metrics.rms_pos_err_m, tr.inside_s / wall, tr.calls


def bench_rotorpy(duration):
    """(sim s per wall s, RMS position error, note) or (None, None, why it was skipped)."""
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.vehicles.hummingbird_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
        from rotorpy.world import World
    except Exception as exc:  # noqa: BLE001 - any import problem skips the row
        return None, None, f"skipped: rotorpy not importable ({type(exc).__name__}: {exc}); pip install rotorpy"
    traj = RotorPyEq36(K)
    f0 = traj.update(0.0)
    w_hover = math.sqrt(quad_params["mass"] * 9.81 / (4.0 * quad_params["k_eta"]))
    x0 = {
        "x": f0["x"], "v": f0["x_dot"], "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3),
        "wind": np.zeros(3), "rotor_speeds": np.full(4, w_hover),
    }
    env = Environment(
        vehicle=Multirotor(quad_params, initial_state=x0),
        controller=SE3Control(quad_params),
        trajectory=traj,
        world=World.empty((-20.0, 20.0, -20.0, 20.0, -20.0, 20.0)),  # eq. (36) leaves the default ±3 m box
        sim_rate=1000,  # the same 1 kHz plant rate; its controller runs every plant step
    )
    t0 = time.perf_counter()
    out = env.run(t_final=duration, use_mocap=False, terminate=False, plot=False, animate_bool=False, verbose=False)
    wall = time.perf_counter() - t0
    flown = float(out["time"][-1])
    err = np.sqrt(np.mean(np.sum((out["state"]["x"] - out["flat"]["x"]) ** 2, axis=1)))
    return flown / wall, float(err), f"hummingbird + SE3Control, ran to t = {flown:.1f} s (exit {out['exit'].name})"


# --------------------------------------------------------------------------------------------
# (c) simulate_many
# --------------------------------------------------------------------------------------------
def many_scenarios(n_flights, duration):
    return [dict(trajectory=Lissajous(K), seed=s, duration_s=duration) for s in range(n_flights)]


def bench_many(n_flights, duration, reps, metrics_only):
    """simulate_many on 1 and 2 Rust threads: (sim-s/wall-s on 1, on 2, speed-up)."""
    sc = many_scenarios(n_flights, duration)
    indiquad.simulate_many(sc[:2], workers=2, metrics_only=True)  # warm-up
    t1 = t2 = math.inf
    for _ in range(reps):  # alternated, so that a burst of other load hits both alike
        t1 = min(t1, best_of(1, lambda: indiquad.simulate_many(sc, workers=1, metrics_only=metrics_only))[0])
        t2 = min(t2, best_of(1, lambda: indiquad.simulate_many(sc, workers=2, metrics_only=metrics_only))[0])
    total = n_flights * duration
    return total / t1, total / t2, t1 / t2


def bench_processes(n_flights, duration, reps):
    """The machine's own 2-vs-1 scaling right now: the same flights (metrics only) on a
    process pool of 2 and of 1 (separate processes share nothing). Speed-up."""
    from concurrent.futures import ProcessPoolExecutor

    sc = many_scenarios(n_flights, duration)
    with ProcessPoolExecutor(max_workers=1) as e1, ProcessPoolExecutor(max_workers=2) as e2:
        for ex, n in ((e1, 1), (e2, 2)):
            indiquad.simulate_many(sc[:n], executor=ex, metrics_only=True)  # start the workers
        t1 = t2 = math.inf
        for _ in range(reps):
            t1 = min(t1, best_of(1, lambda: indiquad.simulate_many(sc, executor=e1, metrics_only=True))[0])
            t2 = min(t2, best_of(1, lambda: indiquad.simulate_many(sc, executor=e2, metrics_only=True))[0])
    return t1 / t2


# --------------------------------------------------------------------------------------------
def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter flights, fewer repetitions")
    args = ap.parse_args()
    lap = 6.0 * math.pi / K
    if args.quick:
        n_steps, reps, sim_s, rotorpy_s, many = 500, 2, 5.0, 2.0, (4, 5.0)
    else:
        n_steps, reps, sim_s, rotorpy_s, many = 2000, 5, lap, lap, (8, 10.0)

    # The scaling rows first and RotorPy (the long one) last: on a shared machine the 2-core
    # figures are the most sensitive to other load.
    m1, m2, speedup_m = bench_many(*many, reps, True)
    speedup_p = bench_processes(*many, reps)
    f1, f2, speedup_f = bench_many(*many, reps, False)
    step_py, step_raw, step_ref, dev = bench_controller(n_steps, reps)
    loop_dc, loop_fast, loop_dev = bench_user_loop(n_steps, reps)
    native, native_err = bench_native(sim_s, 3 * reps)
    native_m = bench_native_metrics_only(sim_s, 3 * reps)
    python, python_err, python_share, python_calls = bench_python_traj(sim_s, max(1, reps // 2))
    rotorpy, rotorpy_err, rotorpy_note = bench_rotorpy(rotorpy_s)

    rows = []  # (what, value, compared with, ratio, target, verdict)

    def add(what, value, other, ratio, target, ok):
        rows.append((what, value, other, ratio, target, "" if ok is None else ("meets" if ok else "MISSES")))

    add(
        f"controller step, indiquad.Controller.step ({n_steps} flight steps)",
        f"{step_py * 1e6:.2f} us",
        f"numpy reference {step_ref * 1e6:.1f} us",
        f"{step_ref / step_py:.0f}x",
        ">= 50x",
        step_ref / step_py >= 50,
    )
    add(
        "controller step, raw _core.Controller.step",
        f"{step_raw * 1e6:.2f} us",
        f"numpy reference {step_ref * 1e6:.1f} us",
        f"{step_ref / step_raw:.0f}x",
        ">= 50x",
        step_ref / step_raw >= 50,
    )
    add("  max |Rust - numpy| (pwm, omega_c / omega_max)", f"{dev:.1e}", "", "", "~1e-9", dev < 1e-8)
    add(
        "user loop: arrays -> Controller.step_arrays",
        f"{loop_fast * 1e6:.2f} us",
        f"Measurement + FlatOutput + step {loop_dc * 1e6:.1f} us",
        f"{loop_dc / loop_fast:.0f}x",
        "<= 10 us",
        loop_fast <= 10e-6,
    )
    add("  max |step_arrays - step| (pwm)", f"{loop_dev:.1e}", "", "", "0 (same inputs)", loop_dev == 0.0)
    add(
        f"simulate, native Lissajous({K}), realistic plant, {sim_s:.1f} s",
        f"{native:.0f}x real time",
        "",
        "",
        ">= 1000x",
        native >= 1000,
    )
    add(
        "  same flight, metrics only (no numpy log), 1 core",
        f"{native_m:.0f}x real time",
        "",
        "",
        ">= 1000x",
        native_m >= 1000,
    )
    add(
        f"simulate, Python-defined eq. (36) trajectory, {sim_s:.1f} s",
        f"{python:.0f}x real time",
        "native Lissajous",
        f"{native / python:.1f}x slower",
        "(may be slower)",
        None,
    )
    add(
        f"  of which in the trajectory's own Python flat_output ({python_calls} calls)",
        f"{python_share:.0%} of the wall time",
        "",
        "",
        "",
        None,
    )
    if rotorpy is None:
        add("RotorPy 3, same trajectory, 1 kHz", rotorpy_note, "", "", ">= 1000x", None)
    else:
        add(
            f"RotorPy 3, same trajectory (z up), 1 kHz, {rotorpy_s:.1f} s",
            f"{rotorpy:.2f}x real time",
            "indiquad native",
            f"{native / rotorpy:.0f}x",
            ">= 1000x",
            native / rotorpy >= 1000,
        )
    n_fl, d_fl = many
    add(
        f"simulate_many {n_fl} x {d_fl:.0f} s, metrics_only, 2 workers vs 1",
        f"{m2:.0f}x vs {m1:.0f}x real time",
        "",
        f"{speedup_m:.2f}x",
        "~2x (near-linear)",
        speedup_m >= 1.8,
    )
    add(
        "  reference: same flights on 2 processes vs 1 (ProcessPoolExecutor)",
        "",
        "",
        f"{speedup_p:.2f}x",
        "(what the machine gives)",
        None,
    )
    add(
        f"simulate_many {n_fl} x {d_fl:.0f} s, full Flight logs, 2 workers vs 1",
        f"{f2:.0f}x vs {f1:.0f}x real time",
        "",
        f"{speedup_f:.2f}x",
        "~2x (near-linear)",
        speedup_f >= 1.8,
    )

    print(f"indiquad {indiquad.__version__} benchmark, Python {sys.version.split()[0]}, numpy {np.__version__}, {os.cpu_count()} CPUs")
    heads = ("measurement", "indiquad", "compared with", "ratio", "target", "verdict")
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(heads)]
    line = " | ".join(h.ljust(w) for h, w in zip(heads, widths))
    print(line)
    print("-+-".join("-" * w for w in widths))
    for r in rows:
        print(" | ".join(c.ljust(w) for c, w in zip(r, widths)))
    notes = [f"tracking RMS position error: native {native_err * 100:.2f} cm, Python trajectory {python_err * 100:.2f} cm"]
    if rotorpy is not None:
        notes.append(f"RotorPy: {rotorpy_note}, RMS position error {rotorpy_err * 100:.1f} cm")
    for n in notes:
        print(n)


if __name__ == "__main__":
    main()
