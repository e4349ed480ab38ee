"""The command line as a new user meets it: one progress style, divergences counted in
every summary, the sweep's full random draw in its CSV, one documented table of defaults, a
plain-words ``faults --help`` and every argument checked before any flight.

Numbers are checked against :func:`indiquad.simulate` (or the plant fields) recomputed here,
not against the commands' own tables.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import math
import pathlib
import re
from typing import Any

import numpy as np
import pytest

import indiquad as iq
from indiquad import _defaults, cli
from indiquad import faults as F
from indiquad import sweep as sw
from indiquad._progress import Progress

from cli_run import run_cli as _run

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"
#: The progress line's shape: done/total, rate and ETA.
PROGRESS_LINE = re.compile(r"^(\d+)/(\d+) [\w ]+, [\d.—]+/s, [\d.]+ s elapsed, ETA [\d.—]+ s")


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _progress_lines(err: str, total: int) -> list[str]:
    """The plain progress lines of ``err``, checked: no carriage return, at most 10, counting up
    to ``total``."""
    assert "\r" not in err
    lines = [ln for ln in err.splitlines() if PROGRESS_LINE.match(ln)]
    assert 1 <= len(lines) <= 10, lines
    done = [int(PROGRESS_LINE.match(ln).group(1)) for ln in lines]  # type: ignore[union-attr]
    assert done == sorted(done) and done[-1] == total, lines
    assert {int(PROGRESS_LINE.match(ln).group(2)) for ln in lines} == {total}  # type: ignore[union-attr]
    return lines


# --- 1. One progress style ------------------------------------------------------------------


def test_progress_off_a_terminal_prints_sparse_plain_lines() -> None:
    out = io.StringIO()
    with Progress(132, "flights", stream=out, tty=False) as p:
        for i in range(132):
            p.advance(note=f"flight {i}")
    text = out.getvalue()
    lines = _progress_lines(text, 132)
    # One line as each tenth is passed (the tenth of 132 is 13.2 flights), the last at the end.
    assert [int(ln.split("/")[0]) for ln in lines] == [14, 27, 40, 53, 66, 80, 93, 106, 119, 132]
    assert lines[-1].startswith("132/132 flights") and lines[-1].endswith("flight 131")
    assert text.count("132/132") == 1  # the end once, even if updated again
    p.update(132)
    assert out.getvalue() == text


def test_progress_tenths_are_each_printed_once() -> None:
    out = io.StringIO()
    p = Progress(20, "runs", stream=out, tty=False)
    for i in range(1, 21):
        p.update(i)
    p.close()
    done = [int(ln.split("/")[0]) for ln in out.getvalue().splitlines()]
    assert done == [2, 4, 6, 8, 10, 12, 14, 16, 18, 20]


def test_progress_on_a_terminal_overwrites_one_line() -> None:
    out = io.StringIO()
    with Progress(3, "flights", stream=out, tty=True) as p:
        for _ in range(3):
            p.advance()
    text = out.getvalue()
    assert text.startswith("\r[") and text.endswith("\n") and text.count("\n") == 1
    last = text.rsplit("\r", 1)[-1]
    assert last.startswith("[" + "#" * 30 + "] 3/3 flights") and "/s" in last and "ETA" in last


def test_progress_follows_isatty_by_default() -> None:
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    assert Progress(1, stream=Tty()).tty and not Progress(1, stream=io.StringIO()).tty


def test_no_command_draws_its_own_progress() -> None:
    """The bar lives in one module: no other module writes carriage returns or per-flight lines."""
    pkg = pathlib.Path(iq.__file__).parent
    for path in pkg.glob("*.py"):
        if path.name != "_progress.py":
            src = path.read_text(encoding="utf-8")
            assert "\\r" not in src, path.name
            assert "class Progress" not in src, path.name


def test_faults_shows_the_shared_progress(capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = _run(["faults", "--quick"], capsys)
    assert rc == 0, err
    total = 3 * sum(f.change is not None for f in F.FAULTS)
    _progress_lines(err, total)
    assert "[1/" not in err  # not one line per flight


def test_ablation_shows_the_shared_progress(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = _run(["ablation", "--seeds", "1"], capsys)
    assert rc == 0, err
    _progress_lines(err, 3 * len(cli.ABLATIONS))
    assert f"{3 * len(cli.ABLATIONS)} flights: {3 * len(cli.ABLATIONS)} finished, 0 diverged or refused." in out


@pytest.mark.parametrize(
    ("argv", "total"),
    [
        (["sweep", "--runs", "5", "--laps", "0.1"], 5),
        (["table2", "--seeds", "1", "--laps", "0.1"], 4),
        (["sensitivity", "--parameters", "mass_factor", "--points", "2", "--seeds", "1", "--laps", "0.1"], 4),
    ],
)
def test_batch_commands_show_the_shared_progress(argv: list[str], total: int, tmp_path: pathlib.Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    extra = {"sweep": ["--csv", str(tmp_path / "s.csv")], "sensitivity": ["--out", str(tmp_path)]}.get(argv[0], [])
    rc, _, err = _run([*argv, *extra], capsys)
    assert rc == 0, err
    _progress_lines(err, total)


# --- 2. Divergences counted in every summary -------------------------------------------------

#: 100 ms between command and motor: every flight of eq. (36) diverges.
BAD = iq.Plant.default().replace(actuator_delay_s=0.1)


def _diverges(k: float, yaw_rate: float, plant: iq.Plant, seed: int, features: iq.Features | None = None) -> bool:
    try:
        iq.simulate(iq.trajectories.Lissajous(k, yaw_rate), plant=plant, seed=seed, duration_s=6 * math.pi / k, features=features)
    except iq.errors.FlightDivergedError:
        return True
    return False


def test_ablation_counts_diverged_flights(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    class BadPlant:
        @staticmethod
        def default() -> iq.Plant:
            return BAD

    monkeypatch.setattr(cli, "Plant", BadPlant)
    monkeypatch.setattr(cli, "ABLATIONS", cli.ABLATIONS[:1])
    windy = BAD.replace(wind_mean_m_s=[3.0, -2.0, 0.0], gust_sigma_m_s=[1.0, 1.0, 0.5])
    expect = [_diverges(1.125, 0.0, BAD, 0), _diverges(0.9, math.pi, BAD, 0), _diverges(0.9, 0.0, windy, 0)]
    assert all(expect), "premise: the 100 ms actuator delay diverges"
    rc, out, err = _run(["ablation", "--seeds", "1"], capsys)
    assert rc == 0, err
    row = next(ln for ln in out.splitlines() if ln.startswith("full controller"))
    # Three RMS cells and the yaw cell of the k = 1.125 case: no flight finished.
    assert row.count("diverged (1/1)") == 4, row
    assert "3 flights: 0 finished, 3 diverged or refused" in out
    assert "full controller, k=1.125: 1/1 diverged (first: " in out


def test_faults_summary_counts_every_flight() -> None:
    ok = F.Result(True, 0.01, 0.02, 0.0, False, True)
    far = F.Result(True, 0.3, 0.8, 0.0, False, True)
    div = F.Result(False, math.nan, math.inf, math.nan, False, True, 3.5)
    ref = F.Result(False, math.nan, math.nan, math.nan, False, True, None, refused=True)
    rows = [F.Row(F.FAULTS[0], full=[ok, div], adaptive=[ok, far], base=[ref, ref])]
    assert F.outcome_counts(rows) == {"flights": 6, "finished": 3, "diverged": 1, "refused": 2, "out_of_bound": 1}
    line = F.counts_line(rows)
    assert line.startswith("6 flights: 3 flown to the end (1 of them outside the 50 cm bound), 1 diverged")
    assert "2 refused before flight" in line and "means over the flights flown to the end" in line


def test_faults_cli_prints_the_count_line(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = _run(["faults", "--quick"], capsys)
    assert rc == 0, err
    m = re.search(r"(\d+) flights: (\d+) flown to the end \((\d+) of them outside the 50 cm bound\), (\d+) diverged .*?, "
                  r"(\d+) refused before flight", out)
    assert m, out[-500:]
    total, done, _, div, refused = map(int, m.groups())
    assert total == 3 * sum(f.change is not None for f in F.FAULTS) and done + div + refused == total
    # The 1.0 s far start is refused for each of the three controllers (tests/test_faults.py).
    assert refused == 3


def test_sweep_title_says_statistics_are_over_survivors(tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run(["sweep", "--runs", "2", "--k", "2.0", "--csv", str(tmp_path / "s.csv")], capsys)
    assert rc == 1
    assert "statistics over the 0 flights that finished, 2 failed" in out
    assert "The statistics above cover the 0 flights that finished only." in out


# --- 3. The full random draw in the sweep CSV ------------------------------------------------


@pytest.mark.parametrize("random_vehicle", [False, True])
def test_sweep_csv_has_every_randomised_quantity(random_vehicle: bool, tmp_path: pathlib.Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    flags = ["--runs", "3", "--laps", "0.1", "--seed", "7"] + (["--random-vehicle"] if random_vehicle else [])
    path = tmp_path / "sweep.csv"
    rc, _, err = _run(["sweep", *flags, "--csv", str(path)], capsys)
    assert rc == 0, err
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        columns = list(reader.fieldnames or [])
        rows = list(reader)
    runs = sw.scenarios(sw.build_args(flags))
    plants = [r["plant"] for r in runs]
    # Every Plant field that the campaign randomises (differs between runs) is in the draw.
    varied = {f.name for f in dataclasses.fields(iq.Plant)
              if len({np.asarray(getattr(p, f.name), dtype=float).tobytes() for p in plants}) > 1}
    fields = sw.draw_fields(random_vehicle)
    assert varied == set(fields), (varied, fields)
    expected_vehicle = ({"mass_factor", "inertia_factors", "k_tau_factors", "k_mu_z_factors", "j_rz_factor",
                         "motor_time_constant_factor", "com_offset_m"} if random_vehicle else
                        {"mass_factor", "inertia_factors", "k_tau_factors"})
    assert set(fields) == expected_vehicle | {"wind_mean_m_s"}
    # The CSV's draw columns are exactly those fields, element by element.
    draw_cols = []
    for name in fields:
        n = np.asarray(getattr(plants[0], name)).size
        draw_cols += [name] if np.ndim(getattr(plants[0], name)) == 0 else [
            f"{name}_{s}" for s in (("x", "y", "z") if n == 3 else [str(i + 1) for i in range(n)])]
    assert columns[: 1 + len(draw_cols)] == ["seed", *draw_cols]
    assert columns[1 + len(draw_cols):][:3] == ["wind_m_s", "status", "reason"]
    # Values reproduce the draw: the CSV holds each run's true plant exactly (repr round trip).
    for row, run, plant in zip(rows, runs, plants):
        assert int(row["seed"]) == run["seed"]
        for name in fields:
            got = [float(row[c]) for c in draw_cols if c == name or c.startswith(name + "_")]
            assert got == list(np.atleast_1d(np.asarray(getattr(plant, name), dtype=float))), name
        assert float(row["wind_m_s"]) == float(np.linalg.norm(plant.wind_mean_m_s))
    if random_vehicle:
        expect = iq.Plant.default().random_vehicle(runs[1]["seed"])
        assert float(rows[1]["motor_time_constant_factor"]) == expect.motor_time_constant_factor
        assert float(rows[1]["com_offset_m_z"]) == float(expect.com_offset_m[2])
    else:
        # The draw itself, rebuilt from the documented recipe: numpy's generator seeded with --seed.
        rng = np.random.default_rng(7)
        base = iq.Plant.default()
        for row in rows:
            ang, wind = rng.uniform(0, 2 * math.pi), rng.uniform(0, 3.0)
            mass, inertia, k_tau = rng.uniform(0.9, 1.1), rng.uniform(0.8, 1.2, 3), rng.uniform(0.95, 1.05, 4)
            assert float(row["mass_factor"]) == base.mass_factor * mass
            assert [float(row[f"inertia_factors_{a}"]) for a in "xyz"] == list(np.asarray(base.inertia_factors) * inertia)
            assert [float(row[f"k_tau_factors_{i}"]) for i in range(1, 5)] == list(np.asarray(base.k_tau_factors) * k_tau)
            assert float(row["wind_mean_m_s_x"]) == wind * math.cos(ang) and float(row["wind_m_s"]) == pytest.approx(wind)


# --- 4. One set of defaults, documented ------------------------------------------------------


def test_every_parser_default_comes_from_the_table() -> None:
    checked = 0
    for name, p in _subparsers().items():
        for a in p._actions:
            flags = [o for o in a.option_strings if o.startswith("--")]
            if not flags or isinstance(a, argparse._HelpAction) or (name, flags[0]) in _defaults.CONDITIONAL:
                continue
            try:
                want = _defaults.default(name, flags[0])
            except KeyError:
                # Not in the table: only flags without a default value (None / off).
                assert a.default in (None, False), (name, flags[0], a.default)
                continue
            if name == "table2" and flags[0] in ("--seeds", "--seed-start", "--seed"):
                assert a.default is None  # resolved by the command (--seed excludes them)
                continue
            assert a.default == want, (name, flags[0], a.default, want)
            checked += 1
    assert checked >= 30


def test_table2_resolves_its_seed_defaults_from_the_table() -> None:
    a = argparse.Namespace(seed=None, seeds=None, seed_start=None)
    assert cli._table2_seeds(a) == list(range(_defaults.default("table2", "--seed-start"),
                                              _defaults.default("table2", "--seeds")))


def test_shared_flags_agree_across_commands_or_say_why() -> None:
    per_flag: dict[str, dict[str, object]] = {}
    for name, p in _subparsers().items():
        for a in p._actions:
            for o in a.option_strings:
                if o.startswith("--") and o != "--help" and a.default not in (None, False):
                    per_flag.setdefault(o, {})[name] = a.default
    for flag, values in per_flag.items():
        if len(set(map(repr, values.values()))) > 1:
            assert all((c, flag) in _defaults.WHY for c in values), (flag, values)
    assert per_flag["--k"] == {"fly": 1.125, "sweep": 0.9}
    assert len(set(map(repr, per_flag["--rate"].values()))) == 1 and len(set(map(repr, per_flag["--laps"].values()))) == 1


def test_help_shows_every_default(capsys: pytest.CaptureFixture[str]) -> None:
    for name, p in _subparsers().items():
        text = " ".join(p.format_help().split())
        for a in p._actions:
            flags = [o for o in a.option_strings if o.startswith("--")]
            if not flags or a.default in (None, False, argparse.SUPPRESS) or a.help is None:
                continue
            shown = _defaults.shown(name, flags[0]) if (name, flags[0]) in _defaults.CONDITIONAL else None
            value = shown if shown is not None else (f"{a.default:g}" if isinstance(a.default, float) else str(a.default))
            assert f"default {value}" in text or f"default: {value}" in text, (name, flags[0], value)
    assert "(default 1.125)" in " ".join(_subparsers()["fly"].format_help().split())
    sweep_help = " ".join(_subparsers()["sweep"].format_help().split())
    assert "(default 0.9)" in sweep_help and _defaults.WHY[("sweep", "--k")] in sweep_help


def test_readme_documents_the_table_of_defaults() -> None:
    text = README.read_text(encoding="utf-8")
    table = cli.defaults_markdown()
    assert table in text, "README's table of CLI defaults is stale: paste indiquad.cli.defaults_markdown()"
    assert "| `--k` | `1.125` |" in table


# --- 5. faults --help in plain words ---------------------------------------------------------


def test_faults_help_explains_every_row_in_plain_words(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = _run(["faults", "--help"], capsys)
    assert rc == 0
    flat = " ".join(out.split())
    assert set(F.PLAIN) == {f.name for f in F.FAULTS}
    for f in F.FAULTS:
        assert f.name in out, f.name
        assert " ".join(F.PLAIN[f.name].split()) in flat, f.name
    for jargon in ("issues 5 and 14", "issue 14", "Features(", "linear_indi", "imu_dropout"):
        assert jargon not in out, jargon
    for col in ("RMS [cm]", "max [cm]", "sat [%]", "in bound"):
        assert col in out
    assert "eq. (36) at k = 0.9 rad/s" in flat and "50 cm" in flat


# --- 6. Arguments checked before any flight --------------------------------------------------


def _no_flights(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(*a: Any, **k: Any) -> Any:
        raise AssertionError("flew before validating the arguments")

    for mod, name in ((cli, "simulate"), (cli, "fly_all"), (sw, "fly_all"), (sw, "simulate_many"), (F, "run")):
        monkeypatch.setattr(mod, name, fail)


@pytest.mark.parametrize(
    ("argv", "arg"),
    [
        (["fly", "--laps", "0"], "--laps"),
        (["fly", "--laps", "-1"], "--laps"),
        (["fly", "--laps", "nan"], "--laps"),
        (["fly", "--k", "0"], "--k"),
        (["fly", "--k", "x"], "--k"),
        (["fly", "--yaw-rate", "inf"], "--yaw-rate"),
        (["fly", "--seed", "-1"], "--seed"),
        (["fly", "--rate", "0"], "--rate"),
        (["fly", "--speed", "-3", "--trajectory", "race"], "--speed"),
        (["fly", "--trajectory", "race", "--laps", "1.5"], "--laps"),
        (["fly", "--trajectory", "loop", "--laps", "0.5"], "--laps"),
        (["fly", "--trajectory", "loop", "--forward-speed", "2"], "--forward-speed"),
        (["fly", "--out", "{file}/sub"], "--out"),
        (["sweep", "--runs", "0"], "--runs"),
        (["sweep", "--k", "-0.9"], "--k"),
        (["sweep", "--mass", "1"], "--mass"),
        (["sweep", "--inertia", "-0.1"], "--inertia"),
        (["sweep", "--k-tau", "nan"], "--k-tau"),
        (["sweep", "--wind", "-1"], "--wind"),
        (["sweep", "--seed", "-1"], "--seed"),
        (["sweep", "--workers", "0"], "--workers"),
        (["sweep", "--csv", "{file}/x.csv"], "--csv"),
        (["faults", "--seeds", "0"], "--seeds"),
        (["faults", "--seed-start", "-1"], "--seed-start"),
        (["ablation", "--seeds", "0"], "--seeds"),
        (["table2", "--rate", "-500"], "--rate"),
    ],
)
def test_bad_arguments_exit_2_naming_the_argument_before_any_flight(
    argv: list[str], arg: str, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_flights(monkeypatch)
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    rc, _, err = _run([a.replace("{file}", str(blocker)) for a in argv], capsys)
    assert rc == 2, err
    assert f"argument {arg}" in err, err
    assert "duration_s" not in err


def test_fly_laps_0_names_laps_not_duration(capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = _run(["fly", "--laps", "0", "--no-plots"], capsys)
    assert rc == 2
    assert "argument --laps: must be a finite number > 0, got 0" in err and "duration_s" not in err


def test_every_subcommand_is_registered_by_an_add_parser_function() -> None:
    """One way to register a subcommand: ``add_parser(sub)``, in cli.py for its own commands and
    in the module that holds the command otherwise; nothing else adds to the parser."""
    import argparse

    from indiquad import cli, faults, results, sensitivity, sweep

    def names(register: Any) -> set[str]:
        sub = argparse.ArgumentParser().add_subparsers()
        register(sub)
        return set(sub.choices)

    registrars = [cli._add_fly, cli._add_table2, cli._add_ablation, cli._add_hover,
                  sweep.add_parser, sensitivity.add_parser, faults.add_parser, results.add_parser]
    each = [names(r) for r in registrars]
    assert all(len(n) == 1 for n in each), each
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == set().union(*each)
