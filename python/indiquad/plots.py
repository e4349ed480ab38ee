"""The figures a reader of the paper expects (Figs. 3–6), written as PNG files."""

from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
import numpy as np  # noqa: E402

from .simulation import Flight  # noqa: E402


def _save(fig: Figure, path: pathlib.Path) -> pathlib.Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_all(flight: Flight, out: pathlib.Path, title: str) -> list[pathlib.Path]:
    """Writes path3d.png (Fig. 3), position_error.png (Fig. 4), speed.png (Fig. 5) and
    yaw_error.png (Fig. 6) to ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    t = flight.time_s
    paths = []

    # Fig. 3: path, plotted z-up (the inertial frame is z-down).
    fig = plt.figure(figsize=(6.4, 5.2))
    ax = fig.add_subplot(projection="3d")
    r, x = flight.ref_position_m, flight.position_m
    ax.plot(r[:, 0], r[:, 1], -r[:, 2], "g-", lw=1.0, label="reference")
    ax.plot(x[:, 0], x[:, 1], -x[:, 2], "b-", lw=0.8, label="flown")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("height −z [m]")
    ax.set_title(f"Path, {title}")
    ax.legend()
    paths.append(_save(fig, out / "path3d.png"))

    # Fig. 4: error components and norm.
    e = flight.position_error_m * 100.0
    fig, axs = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True)
    for i, lab in enumerate("xyz"):
        axs[0].plot(t, e[:, i], lw=0.8, label=f"{lab} − {lab}_ref")
    axs[0].set_ylabel("error [cm]")
    axs[0].legend(ncol=3, fontsize=8)
    axs[0].set_title(f"Position tracking error, {title}")
    axs[1].plot(t, np.linalg.norm(e, axis=1), "k-", lw=0.8)
    axs[1].set_ylabel("‖x − x_ref‖ [cm]")
    axs[1].set_xlabel("t [s]")
    paths.append(_save(fig, out / "position_error.png"))

    # Fig. 5: speed.
    fig, ax = plt.subplots(figsize=(7.0, 3.2))
    ax.plot(t, np.linalg.norm(flight.ref_velocity_m_s, axis=1), "g-", lw=1.0, label="reference")
    ax.plot(t, np.linalg.norm(flight.velocity_m_s, axis=1), "b-", lw=0.8, label="flown")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("‖v‖ [m/s]")
    ax.set_title(f"Speed, {title}")
    ax.legend()
    paths.append(_save(fig, out / "speed.png"))

    # Fig. 6: yaw error.
    fig, ax = plt.subplots(figsize=(7.0, 3.2))
    ax.plot(t, np.degrees(flight.yaw_error_rad), "m-", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("ψ − ψ_ref [deg]")
    ax.set_title(f"Yaw error, {title}")
    paths.append(_save(fig, out / "yaw_error.png"))
    return paths
