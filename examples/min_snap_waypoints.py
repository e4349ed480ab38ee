"""Fly a minimum-snap trajectory through waypoints in the realistic plant.

    python examples/min_snap_waypoints.py
"""

import numpy as np

import indiquad as iq
from indiquad.trajectories import min_snap

# A 3-D figure through five gates (inertial frame, z down: -1.5 is 1.5 m up).
waypoints = np.array([[0, 0, -1.0], [2.5, 1.0, -1.5], [3.0, -1.5, -1.0], [0.0, -2.0, -2.0], [0, 0, -1.0]])
traj = min_snap(waypoints, yaw=[0, 0.5, 1.0, 1.5, 0.0], speed_m_s=4.0)
flight = iq.simulate(traj, seed=1)
m = flight.metrics
print(f"min-snap through {len(waypoints)} waypoints, {traj.lap_time_s:.2f} s")
print(f"RMS position error {100 * m.rms_pos_err_m:.2f} cm, max {100 * m.max_pos_err_m:.2f} cm, top speed {m.max_speed_m_s:.2f} m/s")
