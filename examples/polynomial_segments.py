"""Build a piecewise-polynomial trajectory by hand and fly it.

Each segment holds, per axis, the ascending-power coefficients in the local time t − tᵢ.
Here: a rest-to-rest move of 2 m along x in 2 s with the nonic smoothstep
p(s) = 126s⁵ − 420s⁶ + 540s⁷ − 315s⁸ + 70s⁹ (velocity to snap zero at both ends, so the hold
that follows is C⁴), with z = −1 m throughout.

    python examples/polynomial_segments.py
"""

import numpy as np

import indiquad as iq

T = 2.0
smooth = np.array([0, 0, 0, 0, 0, 126, -420, 540, -315, 70]) / T ** np.arange(10)  # s = t / T
segments = [
    [list(2.0 * smooth), [0.0], [-1.0]],  # x, y, z of segment 1
    [[2.0], [0.0], [-1.0]],  # segment 2: hold
]
traj = iq.trajectories.Polynomial([0.0, T, T + 1.0], segments)
flight = iq.simulate(traj, seed=0)
print(f"{traj!r}: RMS error {100 * flight.metrics.rms_pos_err_m:.2f} cm, top speed {flight.metrics.max_speed_m_s:.2f} m/s")
