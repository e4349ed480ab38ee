"""The maneuvers of ``indiquad.trajectories`` flown by the quaternion attitude law in the
realistic plant: their tracking table (mean ± sd over the held-out seeds 0–9, markdown) and one
3-D panel each (``docs/img/maneuvers.png``, the seed-0 flight with the flown body axes).

    python scripts/maneuvers_figure.py [OUT_DIR] [SEEDS]   (default docs/img, 10)

Each flight is the maneuver's lap plus 1 s of hover (as ``indiquad fly --trajectory``).
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

import indiquad
from indiquad._model import STANDARD_GRAVITY_M_S2
from indiquad.cli import SETTLE_S
from indiquad.errors import FlightDivergedError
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


def _pm(x: list[float]) -> str:
    return f"{np.mean(x):.2f} ± {np.std(x, ddof=1):.2f}" if len(x) > 1 else (f"{x[0]:.2f}" if x else "—")


def main(out: pathlib.Path, n_seeds: int) -> None:
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    opts = indiquad.ControllerOptions(attitude="quaternion")
    plant = indiquad.Plant.default()
    rows = [f"| maneuver | parameters | lap [s] | peak speed [m/s] | peak tilt [deg] | ‖a − g i_z‖ [m/s²] | "
            f"RMS [cm] | max [cm] | yaw RMS [deg] | diverged |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    figs = []
    for name, build in MANEUVERS.items():
        m = build()
        v, tilt, lo, hi = envelope(m)
        dur = m.lap_time_s + SETTLE_S
        res = indiquad.simulate_many([dict(trajectory=m, plant=plant, seed=s, duration_s=dur, controller_options=opts)
                                      for s in range(n_seeds)], metrics_only=True, return_exceptions=True)
        ok = [r for r in res if not isinstance(r, Exception)]
        div = [s for s, r in zip(range(n_seeds), res) if isinstance(r, FlightDivergedError)]
        p = m.params
        extra = {"roll": f", v_f {p['forward_speed_m_s']:g} m/s",
                 "split-s": f", v_f {p['forward_speed_m_s']:g} m/s, {p['lateral_offset_m']:g} m right, {p['drop_m']:g} m lower"}
        desc = f"r {p['radius_m']:g} m, Ω {p['rate_rad_s']:g} rad/s, ε {p['top_speedup']:g}{extra.get(name, '')}"
        rows.append(f"| {name} | {desc} | {m.lap_time_s:.2f} | {v:.2f} | {tilt:.1f} | {lo:.2f} – {hi:.2f} | "
                    f"{_pm([r.rms_pos_err_m * 100 for r in ok])} | {_pm([r.max_pos_err_m * 100 for r in ok])} | "
                    f"{_pm([r.rms_yaw_err_deg for r in ok])} | {len(div)}/{n_seeds} |")
        f = indiquad.simulate(m, plant=plant, seed=0, duration_s=dur, controller_options=opts)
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
    print(f"Maneuvers, quaternion attitude law, realistic plant, seeds 0–{n_seeds - 1} (mean ± sd)\n")
    print("\n".join(rows))
    print(f"\nwrote {out / 'maneuvers.png'}")


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path("docs/img"),
         int(sys.argv[2]) if len(sys.argv) > 2 else 10)
