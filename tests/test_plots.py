"""indiquad.plots: figures returned (not only files), str or Path directories, any format,
equal 3-D axis scales, Flight.plot()."""

from __future__ import annotations

import pathlib

import matplotlib.pyplot as plt
import numpy as np

import indiquad as iq
from indiquad import plots


def _flight() -> iq.Flight:
    return iq.simulate(iq.trajectories.Lissajous(k=0.9), duration_s=2.0, seed=0)


def test_figures_and_flight_plot_return_the_four_figures() -> None:
    f = _flight()
    figs = f.plot("k = 0.9")
    assert list(figs) == ["path3d", "position_error", "speed", "yaw_error"]
    assert all(isinstance(g, plt.Figure) for g in figs.values())
    # Equal scales on the 3-D axes: a 6 mm wobble must not look like a metre.
    ax = figs["path3d"].axes[0]
    spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    np.testing.assert_allclose(spans, spans[0], rtol=1e-12)
    # The error plot shows the flight's own error (cm).
    line = figs["position_error"].axes[1].lines[0]
    np.testing.assert_allclose(line.get_ydata(), 100 * np.linalg.norm(f.position_error_m, axis=1))
    for g in figs.values():
        plt.close(g)


def test_write_all_takes_a_str_directory_and_several_formats(tmp_path: pathlib.Path) -> None:
    out = str(tmp_path / "new" / "dir")
    paths = plots.write_all(_flight(), out, "t", formats=("png", "svg"))
    assert sorted(p.name for p in paths) == sorted(f"{n}.{e}" for n in plots.FIGURES for e in ("png", "svg"))
    assert all(p.stat().st_size > 1000 for p in paths)
    assert plt.get_fignums() == []  # write_all closes what it made
