"""Turn sampled references (t, x, y, z, yaw) from a CSV file into a C⁴ trajectory and fly it.

    python examples/sampled_csv.py [path.csv]

Without an argument it writes a noisy, jittery 50 Hz recording of a circle to a temporary
file first.
"""

import pathlib
import sys
import tempfile

import numpy as np

import indiquad as iq
from indiquad.trajectories import load_samples

if len(sys.argv) > 1:
    path = pathlib.Path(sys.argv[1])
else:
    rng = np.random.default_rng(0)
    t = np.sort(np.linspace(0, 8, 401) + rng.uniform(-0.004, 0.004, 401))
    w = 2 * np.pi / 8
    ramp = np.clip(t / 2, 0, 1) ** 2 * np.clip((8 - t) / 2, 0, 1) ** 2  # start and end at rest
    x, y = 1.5 * np.sin(w * t) * ramp, 1.5 * (1 - np.cos(w * t)) * ramp
    z = -1.0 + 0.002 * rng.standard_normal(t.size)
    path = pathlib.Path(tempfile.mkdtemp()) / "recording.csv"
    np.savetxt(path, np.column_stack([t, x, y, z, 0.3 * t]), delimiter=",", header="t,x,y,z,yaw", comments="")

traj = load_samples(path, knot_spacing_s=0.4)
flight = iq.simulate(traj, seed=0)
print(f"{path.name}: {len(traj.breaks) - 1} segments, RMS error {100 * flight.metrics.rms_pos_err_m:.2f} cm")
