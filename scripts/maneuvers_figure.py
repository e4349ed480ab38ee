"""The maneuvers of ``indiquad.trajectories`` flown by the quaternion attitude law in the
realistic plant: their tracking table (mean ± sd over the held-out seeds 0–9, markdown) and one
3-D panel each (``docs/img/maneuvers.png``, the seed-0 flight with the flown body axes).

    python scripts/maneuvers_figure.py [OUT_DIR]   (default docs/img)

Each flight is the maneuver's lap plus 1 s of hover (as ``indiquad fly --trajectory``).
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

import indiquad
from indiquad import results
from indiquad._model import STANDARD_GRAVITY_M_S2
from indiquad.cli import SETTLE_S
from indiquad.plots import path3d_figure
from indiquad.trajectories import MANEUVERS

G = STANDARD_GRAVITY_M_S2


def envelope(m: indiquad.trajectories.Maneuver, rate_hz: float = 200.0) -> tuple[float, float, float, float]:
    """Peak speed [m/s], peak tilt [deg], min and max ‖a − g i_z‖ [m/s²] of the reference."""
    fs = [m.flat_output(float(x)) for x in np.linspace(0.0, m.lap_time_s, int(m.lap_time_s * rate_hz) + 1)]
    thrust = np.array([f.acceleration - [0.0, 0.0, G] for f in fs])
    n = np.linalg.norm(thrust, axis=1)
    tilt = np.degrees(np.arccos(np.clip(-thrust[:, 2] / n, -1.0, 1.0)))
    speed = max(float(np.linalg.norm(f.velocity)) for f in fs)
    return speed, float(tilt.max()), float(n.min()), float(n.max())


def main(out: pathlib.Path) -> None:
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    # The table: flown and rendered as the README's (indiquad results --only maneuvers).
    table = results.render_maneuvers(results.compute_maneuvers(pathlib.Path(__file__).resolve().parents[1]))
    opts = indiquad.ControllerOptions(attitude="quaternion")
    plant = indiquad.Plant.default()
    figs = []
    for name, build in MANEUVERS.items():
        m = build()
        f = indiquad.simulate(m, plant=plant, seed=0, duration_s=m.lap_time_s + SETTLE_S, controller_options=opts)
        figs.append(path3d_figure(f, f"{name}, seed 0 (flown)", body_axes=14))
    # One image: the panels in rows of three.
    canvases = []
    for fig in figs:
        fig.canvas.draw()
        canvases.append(np.asarray(fig.canvas.buffer_rgba()))  # type: ignore[attr-defined]
        plt.close(fig)
    h, w = max(c.shape[0] for c in canvases), max(c.shape[1] for c in canvases)
    pad = [np.pad(c, ((0, h - c.shape[0]), (0, w - c.shape[1]), (0, 0)), constant_values=255) for c in canvases]
    blank = np.full_like(pad[0], 255)
    per_row = 3
    grid = [pad[i : i + per_row] + [blank] * (per_row - len(pad[i : i + per_row])) for i in range(0, len(pad), per_row)]
    plt.imsave(out / "maneuvers.png", np.concatenate([np.concatenate(r, axis=1) for r in grid], axis=0))
    print("Maneuvers, quaternion attitude law, realistic plant, seeds 0–9 (mean ± sd)\n")
    print(table)
    print(f"\nwrote {out / 'maneuvers.png'}")


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path("docs/img"))
