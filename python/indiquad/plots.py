"""The figures a reader of the paper expects (Figs. 3–6): matplotlib figures from a
:class:`~indiquad.Flight` (:func:`figures`, ``Flight.plot()``), or files (:func:`write_all`)."""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.ticker  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
import numpy as np  # noqa: E402

from ._rotation import rotations_wxyz  # noqa: E402

if TYPE_CHECKING:  # annotations only: simulation imports this module (Flight.plot)
    from .simulation import Flight


#: Colours of the body axes b_x, b_y, b_z in :func:`path3d_figure`.
BODY_AXIS_COLOURS = ("red", "green", "blue")


def path3d_figure(flight: Flight, title: str, body_axes: int = 12, axis_length_m: float | None = None) -> Figure:
    """Fig. 3: reference and flown path, plotted z-up (the inertial frame is z-down), with the
    flown body axes b_x, b_y, b_z (red, green, blue arrows, FRD: b_z points *down* through
    the vehicle, so an upright vehicle shows it pointing down and an inverted one up) at
    ``body_axes`` poses evenly spaced in time along the flown path (0: none). The arrows are
    ``axis_length_m`` long (default 8 % of the path's largest extent). The three axes have
    the same scale. Returns the figure."""
    fig = plt.figure(figsize=(6.4, 5.2))
    ax = fig.add_subplot(projection="3d")
    r, x = flight.ref_position_m, flight.position_m
    ax.plot(r[:, 0], r[:, 1], -r[:, 2], "g-", lw=1.0, label="reference")
    ax.plot(x[:, 0], x[:, 1], -x[:, 2], "b-", lw=0.8, label="flown")
    if body_axes > 0 and len(x) > 0:
        idx = np.linspace(0, len(x) - 1, body_axes).round().astype(int)
        rot = rotations_wxyz(np.asarray(flight.quaternion_wxyz)[idx])
        extent = float(np.max(np.ptp(x, axis=0))) if len(x) > 1 else 0.0
        length = axis_length_m if axis_length_m is not None else max(0.08 * extent, 0.05)
        p = x[idx]
        for i, (colour, name) in enumerate(zip(BODY_AXIS_COLOURS, ("b_x", "b_y", "b_z"))):
            v = rot[:, :, i]
            ax.quiver(p[:, 0], p[:, 1], -p[:, 2], v[:, 0], v[:, 1], -v[:, 2], length=length, color=colour, lw=1.0,
                      arrow_length_ratio=0.25, label=name)
    # Equal scale on the three axes, so that a planar path is not stretched and the arrows
    # keep their lengths and right angles.
    if len(x) > 0:
        pts = np.concatenate([r, x]) * np.array([1.0, 1.0, -1.0])
        lo, hi = np.min(pts, axis=0), np.max(pts, axis=0)
        mid, half = 0.5 * (lo + hi), max(0.5 * float(np.max(hi - lo)), 0.1)
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("height −z [m]")
    ax.set_title(f"Path, {title}")
    ax.legend(fontsize=7)
    return fig


def position_error_figure(flight: Flight, title: str) -> Figure:
    """Fig. 4: the position error's components and its norm [cm] against time."""
    t, e = flight.time_s, flight.position_error_m * 100.0
    fig, axs = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True)
    for i, lab in enumerate("xyz"):
        axs[0].plot(t, e[:, i], lw=0.8, label=f"{lab} − {lab}_ref")
    axs[0].set_ylabel("error [cm]")
    axs[0].legend(ncol=3, fontsize=8)
    axs[0].set_title(f"Position tracking error, {title}")
    axs[1].plot(t, np.linalg.norm(e, axis=1), "k-", lw=0.8)
    axs[1].set_ylabel("‖x − x_ref‖ [cm]")
    axs[1].set_xlabel("t [s]")
    return fig


def speed_figure(flight: Flight, title: str) -> Figure:
    """Fig. 5: reference and flown speed [m/s] against time."""
    t = flight.time_s
    fig, ax = plt.subplots(figsize=(7.0, 3.2))
    ax.plot(t, np.linalg.norm(flight.ref_velocity_m_s, axis=1), "g-", lw=1.0, label="reference")
    ax.plot(t, np.linalg.norm(flight.velocity_m_s, axis=1), "b-", lw=0.8, label="flown")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("‖v‖ [m/s]")
    ax.set_title(f"Speed, {title}")
    ax.legend()
    return fig


def yaw_error_figure(flight: Flight, title: str) -> Figure:
    """Fig. 6: the yaw error [deg] as the attitude law defines yaw (``Flight.heading_rad``)."""
    fig, ax = plt.subplots(figsize=(7.0, 3.2))
    ax.plot(flight.time_s, np.degrees(flight.yaw_error_rad), "m-", lw=0.8, label="heading − reference heading")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("error [deg]")
    ax.set_title(f"Yaw error, {title}")
    ax.legend(fontsize=7)
    return fig


#: The figures of :func:`figures`, by file stem.
FIGURES = {
    "path3d": path3d_figure,
    "position_error": position_error_figure,
    "speed": speed_figure,
    "yaw_error": yaw_error_figure,
}


def figures(flight: Flight, title: str = "") -> dict[str, Figure]:
    """Figs. 3–6 of the paper for ``flight`` as matplotlib figures, by name (:data:`FIGURES`):
    ``path3d`` (with body axes, equal axis scales), ``position_error``, ``speed``,
    ``yaw_error``. The caller owns them (``plt.close(fig)`` when done)."""
    return {name: make(flight, title) for name, make in FIGURES.items()}


def write_all(flight: Flight, out: str | pathlib.Path, title: str = "", formats: Sequence[str] = ("png",)) -> list[pathlib.Path]:
    """Writes :func:`figures` to the directory ``out`` (a ``str`` or ``Path``, created if
    missing) as ``<name>.<format>`` for each of ``formats`` (any matplotlib format: ``png``,
    ``pdf``, ``svg``, ...); returns the paths written."""
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in figures(flight, title).items():
        fig.tight_layout()
        for fmt in formats:
            path = out / f"{name}.{fmt}"
            fig.savefig(path, dpi=110)
            paths.append(path)
        plt.close(fig)
    return paths


@dataclass(frozen=True)
class SensitivityCurve:
    """One line of a sensitivity plot: mean RMS [cm] of the finished flights at each value
    ``x`` (NaN where every flight diverged), and how many of ``flights`` diverged there."""

    label: str
    column: str
    variant: str
    x: np.ndarray
    rms_cm: np.ndarray
    diverged: np.ndarray
    flights: np.ndarray


_VARIANT_STYLE = {"on": ("-", "o"), "off": ("--", "s"), "cal-12ms": (":", "v"), "cal+12ms": ("-.", "^")}


def write_sensitivity(path: pathlib.Path, title: str, xlabel: str, curves: Sequence[SensitivityCurve],
                      paper_rms_cm: Mapping[str, float]) -> pathlib.Path:
    """RMS ‖x − x_ref‖ against a swept parameter, one panel per Table II column: a colour and
    line style per compensation variant, the paper's RMS dotted; a value at which flights
    diverged is marked × along the top of its panel (with the count). The y axis (shared) is
    logarithmic if anything diverged or the curves span more than a factor 20."""
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = list(dict.fromkeys(c.column for c in curves))
    variants = list(dict.fromkeys(c.variant for c in curves))
    colours = {v: f"C{i}" for i, v in enumerate(variants)}
    ncol = 1 if len(columns) <= 1 else 2
    nrow = max(1, math.ceil(len(columns) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(7.0 if ncol == 1 else 11.0, 4.2 if nrow == 1 else 3.4 * nrow), sharex=True, sharey=True,
                             squeeze=False)
    finite = np.concatenate([c.rms_cm[np.isfinite(c.rms_cm)] for c in curves]) if curves else np.zeros(0)
    any_div = any(int(np.sum(c.diverged)) > 0 for c in curves)
    papers = [paper_rms_cm[c] for c in columns if c in paper_rms_cm]
    hi = max(float(np.max(finite)) if finite.size else 1.0, max(papers, default=0.0))
    lo = min(float(np.min(finite)) if finite.size else 1.0, min(papers, default=hi))
    n_div_rows = max((sum(1 for c in curves if c.column == col and int(np.sum(c.diverged)) > 0) for col in columns), default=0)
    log = any_div or (lo > 0 and hi / lo > 20.0)
    x_all = np.concatenate([c.x for c in curves]) if curves else np.zeros(1)
    x0, x1 = float(np.min(x_all)), float(np.max(x_all))
    pad = 0.05 * (x1 - x0) if x1 > x0 else 1.0
    x_mid = 0.5 * (x0 + x1)
    flat = [ax for row in axes for ax in row]
    for ax in flat[len(columns):]:
        ax.set_visible(False)
    for ax, col in zip(flat, columns):
        mine = [c for c in curves if c.column == col]
        for c in mine:
            ls, mk = _VARIANT_STYLE.get(c.variant, ("-", "o"))
            ax.plot(c.x, c.rms_cm, linestyle=ls, marker=mk, ms=4, lw=1.2, color=colours[c.variant], label=c.variant)
        if col in paper_rms_cm:
            ax.axhline(paper_rms_cm[col], color="k", lw=0.8, ls=(0, (1, 3)), alpha=0.8, label="paper (Table II)")
        if log:
            ax.set_yscale("log")
            # Room above the data for the divergence markers.
            ax.set_ylim(lo / 1.5, hi * (2.0 * 1.6 ** n_div_rows))
            ax.yaxis.set_major_locator(matplotlib.ticker.LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
            ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda y, _: f"{y:g}"))
            ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        else:
            ax.set_ylim(0.0, hi * 1.15)
        ax.set_xlim(x0 - pad, x1 + pad)  # the whole range, also where every flight diverged
        # Divergences: × markers in rows along the top (x in data, y in axes coordinates).
        top = ax.get_xaxis_transform()
        row = 0
        for c in mine:
            hit = c.diverged > 0
            if np.any(hit):
                y = 0.95 - 0.065 * row
                ax.scatter(c.x[hit], np.full(int(np.sum(hit)), y), marker="x", s=45, color=colours[c.variant], transform=top,
                           clip_on=False, zorder=5, label="diverged")
                for xv, n, t in zip(c.x[hit], c.diverged[hit], c.flights[hit]):
                    right = float(xv) > x_mid
                    ann = ax.annotate(f"{c.variant}: {int(n)}/{int(t)} diverged", (float(xv), y), xycoords=top,
                                      xytext=(-7 if right else 7, -3), textcoords="offset points", fontsize=7,
                                      color=colours[c.variant], ha="right" if right else "left")
                    ann.set_in_layout(False)
                row += 1
        if len(columns) > 1:
            ax.set_title(col, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel(xlabel)
    for row_axes in axes:
        row_axes[0].set_ylabel("RMS ‖x − x_ref‖ [cm]")
    # One legend for the figure: each label once.
    handles: dict[str, Any] = {}
    for ax in flat[: len(columns)]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.legend(list(handles.values()), list(handles), fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
