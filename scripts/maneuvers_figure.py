"""The maneuvers of ``indiquad.trajectories`` with their reference attitude: one 3-D panel
each (``docs/img/maneuvers.png``) and their reference envelope as a markdown table.

    python scripts/maneuvers_figure.py [OUT_DIR]   (default docs/img)

The body axes drawn are the reference attitude (thrust axis and heading on the Hopf charts,
``Maneuver.reference_quaternion``), not a flight: no attitude law is involved.
"""

from __future__ import annotations

import pathlib
import sys
from types import SimpleNamespace

import numpy as np

import indiquad
from indiquad._model import STANDARD_GRAVITY_M_S2
from indiquad.plots import path3d_figure
from indiquad.trajectories import MANEUVERS

G = STANDARD_GRAVITY_M_S2


def reference(m: indiquad.trajectories.Maneuver, rate_hz: float = 200.0) -> SimpleNamespace:
    t = np.linspace(0.0, m.lap_time_s, int(m.lap_time_s * rate_hz) + 1)
    fs = [m.flat_output(float(x)) for x in t]
    pos = np.array([f.position for f in fs])
    q = np.array([m.reference_quaternion(float(x)) for x in t])
    return SimpleNamespace(t=t, fs=fs, ref_position_m=pos, position_m=pos, quaternion_wxyz=q)


def envelope(r: SimpleNamespace) -> tuple[float, float, float, float]:
    thrust = np.array([f.acceleration - [0.0, 0.0, G] for f in r.fs])
    n = np.linalg.norm(thrust, axis=1)
    tilt = np.degrees(np.arccos(np.clip(-thrust[:, 2] / n, -1.0, 1.0)))
    speed = max(float(np.linalg.norm(f.velocity)) for f in r.fs)
    return speed, float(tilt.max()), float(n.min()), float(n.max())


def main(out: pathlib.Path) -> None:
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    rows = ["| maneuver | parameters | duration [s] | peak speed [m/s] | peak tilt [deg] | ‖a − g i_z‖ [m/s²] |",
            "|---|---|---|---|---|---|"]
    figs = []
    for name, build in MANEUVERS.items():
        m = build()
        r = reference(m)
        v, tilt, lo, hi = envelope(r)
        p = m.params
        extra = {"roll": f", v_f {p['forward_speed_m_s']:g} m/s",
                 "split-s": f", v_f {p['forward_speed_m_s']:g} m/s, {p['lateral_offset_m']:g} m right, {p['drop_m']:g} m lower"}
        desc = f"r {p['radius_m']:g} m, Ω {p['rate_rad_s']:g} rad/s, ε {p['top_speedup']:g}{extra.get(name, '')}"
        rows.append(f"| {name} | {desc} | {m.lap_time_s:.2f} | {v:.2f} | {tilt:.1f} | {lo:.2f} – {hi:.2f} |")
        figs.append(path3d_figure(r, f"{name} (reference attitude)", body_axes=14))  # type: ignore[arg-type]
    # One image: the panels side by side.
    canvases = []
    for f in figs:
        f.canvas.draw()
        canvases.append(np.asarray(f.canvas.buffer_rgba()))  # type: ignore[attr-defined]
        plt.close(f)
    h = max(c.shape[0] for c in canvases)
    row = np.concatenate([np.pad(c, ((0, h - c.shape[0]), (0, 0), (0, 0)), constant_values=255) for c in canvases[:3]], axis=1)
    row2 = np.concatenate([np.pad(c, ((0, h - c.shape[0]), (0, 0), (0, 0)), constant_values=255) for c in canvases[3:]], axis=1)
    row2 = np.pad(row2, ((0, 0), (0, row.shape[1] - row2.shape[1]), (0, 0)), constant_values=255)
    plt.imsave(out / "maneuvers.png", np.concatenate([row, row2], axis=0))
    print("\n".join(rows))
    print(f"\nwrote {out / 'maneuvers.png'}")


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path("docs/img"))
