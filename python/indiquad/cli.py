"""The ``indiquad`` command line: fly the paper's trajectory, reproduce Table II, ablate.

    indiquad fly [--k 1.125] [--yaw-rate 0] [--laps 1] [--seed 0] [--out DIR]
                 [--vehicle default|racer] [--rate 500] [--attitude quaternion|euler]
    indiquad fly --trajectory {loop,roll,split-s,flip,flip-roll} [--radius R] [--omega W]
    indiquad fly --trajectory race --vehicle racer --rate 2000 [--speed 15.5]
    indiquad table2 [--seeds 10] [--seed-start 0] [--out DIR] [--vehicle default|racer] [--rate 500] [--adaptive]
    indiquad ablation [--seeds 3]
    indiquad faults [--seeds 3] [--seed-start 0] [--quick]
    indiquad sweep [--runs 64] [--csv sweep.csv]
    indiquad sensitivity [--columns 1|all] [--seeds 3] [--points 6] [--out DIR]
    indiquad hover
    indiquad results [--only NAME ...] [--file docs/results.json] [--readme README.md] [--no-fly]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import pathlib
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import paper
from ._model import VEHICLE_PRESETS, Features, FlatOutput, Measurement, Quadrotor
from ._table import render
from .controller import ATTITUDE_LAWS, Controller, ControllerOptions
from .errors import FlightDivergedError, IndiquadError
from ._argtypes import HelpFormatter, RawDescriptionHelpFormatter, finite_float, nonnegative_int, positive_float, positive_int
from ._defaults import PER_COMMAND, SHARED, WHY, default, shown
from ._progress import Progress
from .sensitivity import writable_dir
from .simulation import Flight, Metrics, Plant, TrajectoryLike, simulate
from .sweep import ABLATIONS as ABLATIONS  # re-exported: the ablation's variants, read by tests and monkeypatched
from .sweep import SETTLE_S as SETTLE_S  # re-exported: scripts and tests read it here
from .sweep import TUNING_SEEDS_TEXT, ablation, finished_values, fly_all, metrics_of, pm, seed_note, table2_scenarios
from .trajectories import MANEUVERS, Lissajous, Maneuver, race


def _status(msg: str) -> None:
    """A one-off status line on stderr (the flights themselves show :class:`~indiquad._progress.Progress`)."""
    print(msg, file=sys.stderr, flush=True)


def _plant(name: str) -> Plant:
    return Plant.ideal() if name == "ideal" else Plant.default()


def _fly(k: float, yaw_rate: float, laps: float, seed: int, plant: Plant, features: Features | None = None,
         attitude: str = "quaternion", quad: Quadrotor | None = None, rate_hz: float = 500.0) -> Flight:
    traj = Lissajous(k, yaw_rate)
    return simulate(traj, quad=quad, plant=plant, seed=seed, duration_s=laps * 6.0 * math.pi / k, features=features,
                    rate_hz=rate_hz, controller_options=ControllerOptions(attitude=attitude))


#: Table II's rows (:data:`indiquad.paper.ROWS`).
_ROWS = paper.ROWS


def _yaw_label(yr: float) -> str:
    for v, s in ((0.0, "0"), (math.pi / 2, "π/2"), (math.pi, "π")):
        if abs(yr - v) < 1e-9:
            return s
    return f"{yr:g}"


#: Laps of the race when ``--laps`` is not given (:data:`indiquad._defaults.CONDITIONAL`).
_RACE_LAPS = 2.0



def _usage_error(argument: str, message: str) -> SystemExit:
    """An argparse-style usage error of ``indiquad fly`` (exit status 2)."""
    print(f"indiquad fly: error: argument {argument}: {message}", file=sys.stderr)
    return SystemExit(2)


def _build_maneuver(a: argparse.Namespace) -> Maneuver:
    laps = 1.0 if a.laps is None else a.laps
    if laps != int(laps) or laps < 1:
        raise _usage_error("--laps", f"a maneuver flies whole laps, got {laps:g}")
    kw: dict[str, object] = {"radius_m": a.radius, "rate_rad_s": a.omega}
    if a.trajectory != "split-s":
        kw["laps"] = int(laps)
    if a.forward_speed is not None:
        if a.trajectory not in ("roll", "split-s"):
            raise _usage_error("--forward-speed", f"applies to roll and split-s, not {a.trajectory}")
        kw["forward_speed_m_s"] = a.forward_speed
    if a.trajectory == "flip-roll":
        return MANEUVERS["flip"]("roll", **kw)  # type: ignore[no-any-return]
    return MANEUVERS[a.trajectory](**kw)  # type: ignore[no-any-return]


def _report_flight(a: argparse.Namespace, f: Flight, wall: float, title: str, rows: list[list[object]], headers: list[str]) -> int:
    """Prints a flight's tracking table and, unless ``--no-plots``, writes its plots and log."""
    where = f"{a.vehicle} vehicle, {a.rate:g} Hz, seed {a.seed}, {a.plant} plant"
    print(render(headers, rows, title=f"Tracking, {title} ({where}, {f.duration_s:.1f} s flight)"))
    print(f"\nsimulated {f.duration_s:.1f} s in {wall:.2f} s wall ({f.duration_s / wall:.0f}× real time)")
    if not a.no_plots:
        out = pathlib.Path(a.out)
        from .plots import write_all

        paths = write_all(f, out, title)
        f.save_npz(str(out / "flight.npz"))
        print(f"wrote {', '.join(p.name for p in paths)} and flight.npz to {out}/")
    return 0


def cmd_fly(a: argparse.Namespace) -> int:
    """``indiquad fly``: eq. (36) with its Table II column, the minimum-snap race beside the
    TCST hardware figure, or a maneuver through inverted flight. The pre-flight check follows
    the attitude law (``simulate`` drops the tilt limit under the quaternion law)."""
    if not a.no_plots:
        # The output directory must be writable before the flight is flown.
        w = writable_dir(a.out)
        if isinstance(w, str):
            raise _usage_error("--out", w)
    opts = ControllerOptions(attitude=a.attitude)
    plant = _plant(a.plant)
    quad = Quadrotor.preset(a.vehicle)
    ref: dict[str, float] | None = None
    ref_name = "paper"
    if a.trajectory == "race":
        laps = _RACE_LAPS if a.laps is None else a.laps
        if laps != int(laps) or laps < 1:
            raise _usage_error("--laps", f"a race flies whole laps (an integer >= 1), got {laps:g}")
        traj: TrajectoryLike = race(a.speed, int(laps), quad=quad)
        duration = traj.lap_time_s  # type: ignore[attr-defined]
        title, ref, ref_name = f"race at {a.speed:g} m/s peak", paper.TCST_3D, "TCST (hardware)"
    elif a.trajectory != "lissajous":
        maneuver = _build_maneuver(a)
        traj, duration = maneuver, maneuver.lap_time_s + SETTLE_S
        title = f"{a.trajectory}"
    else:
        laps = 1.0 if a.laps is None else a.laps
        traj, duration = Lissajous(a.k, a.yaw_rate), laps * 6.0 * math.pi / a.k
        col = paper.column_for(a.k, a.yaw_rate)
        ref = {} if col is None else dataclasses.asdict(col)
        title = f"k = {a.k:g} rad/s, ψ̇_ref = {_yaw_label(a.yaw_rate)} rad/s"
    title += f", {a.attitude} attitude law"
    _status(f"flying {title}: {a.vehicle} vehicle, {a.rate:g} Hz, seed {a.seed}, {a.plant} plant, {duration:.2f} s ...")
    t0 = time.perf_counter()
    f = simulate(traj, quad=quad, plant=plant, seed=a.seed, duration_s=duration, rate_hz=a.rate, controller_options=opts)
    wall = time.perf_counter() - t0
    m = dataclasses.asdict(f.metrics)
    if ref is None:
        return _report_flight(a, f, wall, title, [[label, m[key] * scale] for label, key, _, scale in _ROWS], ["metric", "indiquad"])
    rows = [[label, ref.get(pkey, "—"), m[key] * scale] for label, key, pkey, scale in _ROWS]
    return _report_flight(a, f, wall, title, rows, ["Table II row", ref_name, "indiquad"])


def _table2_seeds(a: argparse.Namespace) -> list[int] | str:
    """The seeds of ``indiquad table2`` (``--seed`` is ``--seed-start S --seeds 1``), or an error message."""
    if a.seed is not None:
        if a.seeds is not None or a.seed_start is not None:
            return "--seed flies one seed; use --seed-start with --seeds for several"
        return [a.seed]
    start = int(default("table2", "--seed-start")) if a.seed_start is None else a.seed_start
    n = int(default("table2", "--seeds")) if a.seeds is None else a.seeds
    return list(range(start, start + n))


def cmd_table2(a: argparse.Namespace) -> int:
    seeds = _table2_seeds(a)
    if isinstance(seeds, str):
        print(f"indiquad table2: error: argument --seed: {seeds}", file=sys.stderr)
        return 2
    out: pathlib.Path | None = None
    if a.out:
        w = writable_dir(a.out)
        if isinstance(w, str):
            print(f"indiquad table2: error: argument --out: {w}", file=sys.stderr)
            return 2
        out = w
    plant = _plant(a.plant)
    n = len(seeds)
    note_seeds = seed_note(seeds)
    laps = "one lap" if a.laps == 1.0 else f"{a.laps:g} lap(s)"
    law = f"{a.attitude} attitude law" + (", adaptive INDI" if a.adaptive else "")
    _status(f"Table II: {len(paper.TABLE_II)} columns × {n} seed(s) ({note_seeds}), {a.plant} plant, {a.vehicle} vehicle, "
            f"{a.rate:g} Hz, {law}, {laps} each ...")
    quad = Quadrotor.preset(a.vehicle)
    scen = table2_scenarios(seeds, plant=plant, quad=quad, rate_hz=a.rate, attitude=a.attitude, laps=a.laps, adaptive=a.adaptive)
    results = fly_all(scen, workers=a.workers, what="Table II flights")
    per_col = [results[i * n : (i + 1) * n] for i in range(len(paper.TABLE_II))]

    headers = ["Table II row"]
    cols: list[list[object]] = [[label] for label, *_ in _ROWS]
    cols.append(["diverged flights"])
    flights: list[dict[str, object]] = []
    notes = []
    for c, res in zip(paper.TABLE_II, per_col):
        headers += [f"{c.label} paper", "sim" if n == 1 else f"sim (n={n})"]
        ok = [metrics_of(r) for r in res if not isinstance(r, FlightDivergedError)]
        div = [s for s, r in zip(seeds, res) if isinstance(r, FlightDivergedError)]
        for row, (_, key, pkey, scale) in zip(cols, _ROWS):
            vals = finished_values(res, key, scale)
            if vals.size == 0:
                cell: object = "diverged"
            elif n == 1:
                cell = float(vals[0])
            elif vals.size == 1:
                cell = f"{float(vals[0]):.2f} (1 flight)"
            else:
                cell = pm(float(np.mean(vals)), float(np.std(vals, ddof=1)))
            row += [getattr(c, pkey), cell]
        cols[-1] += ["—", f"{len(div)}/{n}"]
        for s, r in zip(seeds, res):
            m = metrics_of(r)
            t_div = r.t_s if isinstance(r, FlightDivergedError) else None
            rec: dict[str, object] = {"column": c.label, "k_rad_s": c.k_rad_s, "yaw_rate_rad_s": c.yaw_rate_rad_s, "seed": s,
                                      "diverged": int(isinstance(r, FlightDivergedError)), "t_diverged_s": "" if t_div is None else t_div}
            for _, key, pkey, scale in _ROWS:
                rec[pkey] = getattr(m, key) * scale
            flights.append(rec)
        if ok:
            mean_rms = float(np.mean([m.rms_pos_err_m for m in ok])) * 100.0
            over = "" if not div else f" over the {len(ok)} finished flights"
            note = f"{c.label}: mean RMS {mean_rms:.2f} cm = {mean_rms / c.rms_pos_err_cm:.2f}× the paper's {c.rms_pos_err_cm:.1f} cm{over}"
        else:
            note = f"{c.label}: every flight diverged (paper {c.rms_pos_err_cm:.1f} cm)"
        note += f"; {len(div)}/{n} diverged" + (f" (seeds {', '.join(map(str, div))})" if div else "")
        notes.append(note)
    what = "one seed" if n == 1 else f"mean ± sd over {n} seeds"
    setup = "" if (a.vehicle, a.rate) == ("default", 500.0) else f"{a.vehicle} vehicle at {a.rate:g} Hz, "
    title = f"Table II: paper vs indiquad ({setup}{a.plant} plant, {law}, {laps} each, {what}; {note_seeds})"
    print(render(headers, cols, title=title))
    print()
    for note in notes:
        print(note)
    n_div = sum(isinstance(r, FlightDivergedError) for r in results)
    if n_div:
        print(f"{n_div} of {len(results)} flights diverged (the simulator stops a flight when ‖x − x_ref‖ > 5 m; first: "
              f"{next(r for r in results if isinstance(r, FlightDivergedError))}); each cell is over the flights that finished.")
    if out is not None:
        with open(out / "table2.csv", "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=list(flights[0]))
            wr.writeheader()
            wr.writerows(flights)
        with open(out / "table2_summary.csv", "w", newline="") as fh:
            wr2 = csv.writer(fh)
            wr2.writerow(["column", "row", "paper", "mean", "sd", "finished", "diverged", "seeds"])
            for c, res in zip(paper.TABLE_II, per_col):
                ok = [metrics_of(r) for r in res if not isinstance(r, FlightDivergedError)]
                for label, key, pkey, scale in _ROWS:
                    vals = finished_values(res, key, scale)
                    mean = float(np.mean(vals)) if vals.size else math.nan
                    sd = float(np.std(vals, ddof=1)) if vals.size > 1 else math.nan
                    wr2.writerow([c.label, label, getattr(c, pkey), mean, sd, len(ok), n - len(ok), f"{seeds[0]}-{seeds[-1]}"])
        written = ["table2.csv", "table2_summary.csv"]
        if not a.no_plots:
            from .plots import write_all

            # Plots and the full log of the first seed's flight of each column.
            with Progress(len(paper.TABLE_II), "plotted flights") as prog:
                for i, c in enumerate(paper.TABLE_II):
                    try:
                        f = _fly(c.k_rad_s, c.yaw_rate_rad_s, a.laps, seeds[0], plant, attitude=a.attitude, quad=quad, rate_hz=a.rate)
                    except FlightDivergedError:
                        prog.update(i + 1, f"{c.label}: diverged, not plotted")
                        continue
                    d = out / f"k{c.k_rad_s:g}_yaw{c.yaw_rate_rad_s:.3f}"
                    write_all(f, d, f"{c.label}, seed {seeds[0]}")
                    f.save_npz(str(d / "flight.npz"))
                    prog.update(i + 1, c.label)
            written.append(f"plots and flight.npz of seed {seeds[0]} per column")
        print(f"\nwrote {', '.join(written)} to {out}/")
    return 0


def cmd_ablation(a: argparse.Namespace) -> int:
    ns = a.seeds
    abl = ablation(ABLATIONS, Plant.default(), ns)
    headers = ["variant"] + [f"{c} RMS [cm]" for c in abl.cases] + [f"{abl.cases[0]} yaw RMS [deg]"]
    total = len(abl.results)
    print(render(headers, abl.rows, title=f"Ablation: one lap each, mean over {ns} seed(s), realistic plant (drag, wind, sensors)"))
    n_bad = sum(not isinstance(r, Metrics) for r in abl.results)
    print(f"\n{total} flights: {total - n_bad} finished, {n_bad} diverged or refused"
          + (" (a cell marked 'n/N div.' is the mean over the flights that finished):" if n_bad else "."))
    for line in abl.failures:
        print(f"  {line}")
    return 0


def cmd_hover(a: argparse.Namespace) -> int:
    q = Quadrotor.default()
    c = Controller(q)
    w = q.hover_speed_rad_s()
    m = Measurement(np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3), np.array([0.0, 0.0, -9.80665]), np.full(4, w))
    o = c.step(m, FlatOutput.hover())
    rows = [[k, np.array2string(np.asarray(v), precision=5) if isinstance(v, np.ndarray) else v] for k, v in o.to_dict().items()]
    print(render(["output", "value"], rows, title="One controller step at hover with zero error (default vehicle)"))
    return 0


def _add_fly(sub: Any) -> None:
    """Registers ``indiquad fly``."""
    f = sub.add_parser("fly", help="fly eq. (36) (or a maneuver through inverted flight) and print its metrics",
                       formatter_class=HelpFormatter,
                       description="Flies eq. (36) and prints its Table II column beside the paper's; with --trajectory, "
                       "flies an aerobatic maneuver from hover to hover (plus 1 s of hover) with the quaternion attitude "
                       f"law and the tilt-free pre-flight check. k defaults to {shown('fly', '--k')} here: "
                       f"{WHY[('fly', '--k')]} (`indiquad sweep` defaults to {shown('sweep', '--k')}).")
    f.add_argument("--trajectory", choices=["lissajous", "race", *MANEUVERS], default=default("fly", "--trajectory"),
                   help="lissajous: eq. (36); race: the minimum-snap race of indiquad.trajectories.race (--speed, whole "
                   "--laps; fly it with --vehicle racer); loop: vertical loop; roll: barrel roll; split-s: half roll and "
                   "half loop down; flip / flip-roll: tight pitch / roll flip (default %(default)s)")
    f.add_argument("--k", type=positive_float, default=default("fly", "--k"), help="lissajous: speed parameter k [rad/s] (default %(default)g)")
    f.add_argument("--yaw-rate", type=finite_float, default=default("fly", "--yaw-rate"),
                   help="lissajous: reference yaw rate [rad/s] (default %(default)g)")
    f.add_argument("--laps", type=positive_float, default=None,
                   help="lissajous: laps of 6π/k s; maneuvers: whole laps; race: whole laps "
                   f"(default {shown('fly', '--laps')})")
    f.add_argument("--radius", type=positive_float, default=None, help="maneuvers: radius [m] (default: the maneuver's)")
    f.add_argument("--omega", type=positive_float, default=None,
                   help="maneuvers: phase rate Ω [rad/s]; r Ω²(1 + 0.3)² must exceed g (default: the maneuver's)")
    f.add_argument("--speed", type=positive_float, default=default("fly", "--speed"), help="race: peak speed [m/s] (default %(default)g)")
    f.add_argument("--forward-speed", type=finite_float, default=None,
                   help="roll, split-s: speed along the heading [m/s] (default: the maneuver's)")
    f.add_argument("--attitude", choices=list(ATTITUDE_LAWS), default=default("fly", "--attitude"),
                   help="attitude law: quaternion (the TCST journal form, flies inverted) or euler (the CDC "
                   "paper's ZYX law, which keeps the 80° tilt limit of the pre-flight check) (default %(default)s)")
    f.add_argument("--seed", type=nonnegative_int, default=default("fly", "--seed"), help="random seed of the plant (default %(default)s)")
    f.add_argument("--plant", choices=["realistic", "ideal"], default=default("fly", "--plant"),
                   help="realistic: drag, wind, sensor noise and hardware timing; ideal: every effect off (default %(default)s)")
    f.add_argument("--vehicle", choices=list(VEHICLE_PRESETS), default=default("fly", "--vehicle"),
                   help="vehicle preset: the paper's 980 g quadrotor or the TCST-like 5-inch racer (default %(default)s)")
    f.add_argument("--rate", type=positive_float, default=default("fly", "--rate"),
                   help="controller rate [Hz] (default %(default)g, the CDC paper's; the TCST vehicle ran at 2000). A plant "
                   "slower than the controller steps at the controller rate")
    f.add_argument("--out", default=default("fly", "--out"), help="directory for plots and the log (default %(default)s)")
    f.add_argument("--no-plots", action="store_true", help="print the metrics only")
    f.set_defaults(func=cmd_fly)


def _add_table2(sub: Any) -> None:
    """Registers ``indiquad table2``."""
    t = sub.add_parser(
        "table2",
        help="all four columns of Table II, paper vs simulation, mean ± sd over held-out seeds",
        formatter_class=HelpFormatter,
        description="Flies every Table II column for the seeds --seed-start … --seed-start + --seeds − 1 (default 0–9, the held-out "
        f"REPORTING seeds; the gains were tuned on seeds {TUNING_SEEDS_TEXT}) and prints mean ± sd per row beside "
        "the paper's numbers. A diverged flight is counted, not dropped.",
    )
    t.add_argument("--seeds", type=positive_int, default=None,
                   help=f"number of seeds (default {shown('table2', '--seeds')}: seeds 0–9, held-out reporting seeds)")
    t.add_argument("--seed-start", type=nonnegative_int, default=None, help=f"first seed (default {shown('table2', '--seed-start')})")
    t.add_argument("--seed", type=nonnegative_int, default=None,
                   help="fly this one seed only (same as --seed-start S --seeds 1; default: the --seeds seeds)")
    t.add_argument("--laps", type=positive_float, default=default("table2", "--laps"), help="laps of 6π/k s per flight (default %(default)g)")
    t.add_argument("--plant", choices=["realistic", "ideal"], default=default("table2", "--plant"),
                   help="realistic: the default plant with hardware timing; ideal: every effect off (default %(default)s)")
    t.add_argument("--attitude", choices=list(ATTITUDE_LAWS), default=default("table2", "--attitude"),
                   help="attitude law: quaternion (TCST journal form) or euler (the CDC paper's ZYX law) (default %(default)s)")
    t.add_argument("--adaptive", action="store_true",
                   help="adaptive INDI on (ControllerOptions(adapt_effectiveness=True); default: off, the fixed model)")
    t.add_argument("--vehicle", choices=list(VEHICLE_PRESETS), default=default("table2", "--vehicle"),
                   help="vehicle preset: the paper's 980 g quadrotor or the TCST-like 5-inch racer (default %(default)s)")
    t.add_argument("--rate", type=positive_float, default=default("table2", "--rate"), help="controller rate [Hz] (default %(default)g, the paper's)")
    t.add_argument("--workers", type=positive_int, default=None, help="threads (default: one per CPU)")
    t.add_argument("--out", default=None, help="also write table2.csv (per flight), table2_summary.csv and the first seed's plots "
                   "and logs to this directory (default: print only)")
    t.add_argument("--no-plots", action="store_true", help="with --out: only the CSV files")
    t.set_defaults(func=cmd_table2)


def _add_ablation(sub: Any) -> None:
    """Registers ``indiquad ablation``."""
    b = sub.add_parser("ablation", help="switch parts of the controller off in turn", formatter_class=HelpFormatter,
                       description="Flies eq. (36) with each part of the controller switched off in turn, at k = 1.125, "
                       "at k = 0.9 with ψ̇ = π, and at k = 0.9 in 3.6 m/s wind with gusts, one lap each in the realistic "
                       "plant, and prints the mean RMS position error over the seeds. A flight that diverges is counted "
                       "in its cell and below the table, not dropped.")
    b.add_argument("--seeds", type=positive_int, default=default("ablation", "--seeds"),
                   help="seeds per variant and case, from seed 0 (default %(default)s)")
    b.set_defaults(func=cmd_ablation)


def _add_hover(sub: Any) -> None:
    """Registers ``indiquad hover``."""
    h = sub.add_parser("hover", help="step the controller once at hover and print its output")
    h.set_defaults(func=cmd_hover)


def build_parser() -> argparse.ArgumentParser:
    """The ``indiquad`` parser: every subcommand is registered the same way, by an
    ``add_parser(sub)`` function (this module's own commands, and the modules that hold theirs:
    :mod:`indiquad.sweep`, :mod:`indiquad.sensitivity`, :mod:`indiquad.faults`, :mod:`indiquad.results`)."""
    p = argparse.ArgumentParser(prog="indiquad", description="INDI + differential-flatness quadrotor control (Tal & Karaman)")
    from . import __version__, faults, results, sensitivity, sweep

    p.add_argument("--version", action="version", version=f"indiquad {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for add_parser in (_add_fly, _add_table2, _add_ablation, sweep.add_parser, sensitivity.add_parser, _add_hover,
                       faults.add_parser, results.add_parser):
        add_parser(sub)
    return p


def defaults_markdown() -> str:
    """The README's table of CLI defaults (from :mod:`indiquad._defaults`): one row per flag (shared
    ones first), one column per command that has it."""
    commands = list(PER_COMMAND)
    flags: list[str] = list(SHARED)
    for c in commands:
        flags += [f for f in PER_COMMAND[c] if f not in flags]
    has = _flags_of(build_parser())
    lines = ["| flag | " + " | ".join(f"`{c}`" for c in commands) + " |", "|---|" + "---|" * len(commands)]
    for f in flags:
        cells = [f"`{shown(c, f)}`" if f in has.get(c, set()) else "" for c in commands]
        lines.append(f"| `{f}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _flags_of(parser: argparse.ArgumentParser) -> dict[str, set[str]]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: {o for a in p._actions for o in a.option_strings if o.startswith("--")} for name, p in sub.choices.items()}


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except IndiquadError as e:
        print(f"indiquad: {type(e).__name__}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
