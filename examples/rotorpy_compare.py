"""indiquad's INDI controller against RotorPy's own SE3 controller, in RotorPy (an independent
simulator), on the paper's trajectory eq. (36) scaled to the vehicle.

    pip install "indiquad[rotorpy]"
    python examples/rotorpy_compare.py [--vehicles px4_sihsim_quadx hummingbird] [--t-final 8]

Both controllers fly the same run: same vehicle, RotorPy's aerodynamics on, the same wind
(RotorPy's ConstantWind + SinusoidWind), the same start on the reference state, sim_rate 500 Hz,
numpy seed 0 (indiquad's accelerometer and gyro noise come from RotorPy's Imu model). The RMS
position error is over every simulator step of the run.
"""

from __future__ import annotations

import argparse
import importlib
import time
from typing import Any

import numpy as np

import indiquad as iq
from indiquad.integrations import rotorpy as irp


MeanPlusSinusoidWind = irp.MeanPlusSinusoidWind


def fly(quad_params: dict[str, Any], controller: Any, trajectory: Any, t_final: float, rate_hz: float, seed: int) -> float:
    """RMS position error [m] of one RotorPy flight that starts on the reference."""
    from rotorpy.environments import Environment
    from rotorpy.vehicles.multirotor import Multirotor

    x0 = irp.reference_initial_state(quad_params, trajectory.update(0.0))
    vehicle = Multirotor(quad_params, initial_state=x0, control_abstraction="cmd_motor_speeds", aero=True)
    wind = MeanPlusSinusoidWind([1.5, -1.0, 0.0], [1.0, 1.0, 0.3], [0.3, 0.5, 0.7])
    np.random.seed(seed)
    env = Environment(vehicle=vehicle, controller=controller, trajectory=trajectory, wind_profile=wind, sim_rate=rate_hz)
    result = env.run(t_final=t_final, terminate=False)
    if result["exit"].name != "TIMEOUT":
        raise RuntimeError(f"flight ended early: {result['exit'].value}")
    err = np.linalg.norm(result["state"]["x"] - result["flat"]["x"], axis=1)
    return float(np.sqrt(np.mean(err**2)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vehicles", nargs="+", default=["px4_sihsim_quadx", "hummingbird"], help="RotorPy params modules (rotorpy.vehicles.<name>_params)")
    ap.add_argument("--t-final", type=float, default=8.0, help="flight duration [s]")
    ap.add_argument("--k", type=float, default=0.7, help="eq. (36) speed factor")
    ap.add_argument("--r-xy", type=float, default=1.5, help="eq. (36) horizontal radius [m]")
    ap.add_argument("--r-z", type=float, default=0.5, help="eq. (36) vertical radius [m]")
    ap.add_argument("--rate", type=float, default=500.0, help="RotorPy sim_rate = controller rate [Hz]")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    from rotorpy.controllers.quadrotor_control import SE3Control

    lis = iq.trajectories.Lissajous(k=args.k, r_xy=args.r_xy, r_z=args.r_z)
    traj = irp.as_rotorpy_trajectory(lis)
    t = np.linspace(0.0, lis.lap_time_s or args.t_final, 4000)
    peak = max(float(np.linalg.norm(lis.flat_output(s).acceleration - [0.0, 0.0, irp.ROTORPY_GRAVITY_M_S2])) for s in t)
    print(
        f"eq. (36) k={args.k:g} r_xy={args.r_xy:g} m r_z={args.r_z:g} m (peak ‖a − g‖ {peak:.1f} m/s²), "
        f"{args.t_final:g} s, sim_rate {args.rate:g} Hz, aero on, wind 1.5/−1.0/0 m/s + sinusoids, seed {args.seed}"
    )
    rows = []
    t0 = time.time()
    for name in args.vehicles:
        qp = importlib.import_module(f"rotorpy.vehicles.{name}_params").quad_params
        limit = 4 * qp["k_eta"] * qp["rotor_speed_max"] ** 2 / qp["mass"]
        indi = fly(qp, irp.IndiController(qp, rate_hz=args.rate), traj, args.t_final, args.rate, args.seed)
        se3 = fly(qp, SE3Control(qp), traj, args.t_final, args.rate, args.seed)
        rows.append((name, peak / limit, indi, se3))
    print()
    print("| vehicle | peak thrust / max | indiquad RMS [cm] | SE3 RMS [cm] | SE3 / indiquad |")
    print("|---|---|---|---|---|")
    for name, frac, indi, se3 in rows:
        print(f"| {name} | {frac:.0%} | {indi * 100:.2f} | {se3 * 100:.2f} | {se3 / indi:.1f} |")
    print(f"\n({time.time() - t0:.0f} s wall)")


if __name__ == "__main__":
    main()
