"""The defaults of every ``indiquad`` command, in one table.

Every parser takes its defaults from here (:func:`default`), its ``--help`` prints them, and
the README's table of CLI defaults is :func:`markdown` (``tests/test_cli_ux.py`` checks all
three). A flag that several commands share has one default in :data:`SHARED`; a command
overrides it only in :data:`PER_COMMAND`, with the reason in :data:`WHY`.
"""

from __future__ import annotations

import os
from typing import Any

#: Defaults shared by every command that has the flag.
SHARED: dict[str, object] = {
    "--vehicle": "default",
    "--plant": "realistic",
    "--rate": 500.0,
    "--attitude": "quaternion",
    "--yaw-rate": 0.0,
    "--laps": 1.0,
    "--seed": 0,
    "--seed-start": 0,
}

#: Defaults of one command only, or a command's own value of a shared flag (see :data:`WHY`).
PER_COMMAND: dict[str, dict[str, object]] = {
    "fly": {"--k": 1.125, "--trajectory": "lissajous", "--speed": 15.5, "--out": "indiquad-out"},
    "table2": {"--seeds": 10},
    "ablation": {"--seeds": 3},
    "faults": {"--seeds": 3},
    "sweep": {"--k": 0.9, "--runs": 64, "--mass": 0.1, "--inertia": 0.2, "--k-tau": 0.05, "--wind": 3.0, "--csv": "sweep.csv"},
    "sensitivity": {"--seeds": 3, "--points": 6, "--columns": "1", "--parameters": "all",
                    "--out": os.path.join("indiquad-out", "sensitivity")},
}

#: Why a command's default differs from another command's for the same flag.
WHY: dict[tuple[str, str], str] = {
    ("fly", "--k"): "the paper's fastest Table II column (k = 1.125 rad/s), the one the README's first command flies",
    ("sweep", "--k"): "k = 0.9 rad/s, the speed of three of the four Table II columns and of `indiquad faults`, "
                      "so a campaign's spread compares with those tables",
    ("fly", "--out"): "the plots and log of one flight go to indiquad-out/",
    ("sensitivity", "--out"): "a subdirectory of fly's, so the two never overwrite each other's files",
}

#: Defaults that depend on another flag, or mean "not given": the parser keeps ``None`` and the
#: command resolves it.
CONDITIONAL: dict[tuple[str, str], str] = {
    ("fly", "--laps"): "1, or 2 for the race",
    ("faults", "--seeds"): "3, or 1 with --quick",
    ("table2", "--seed"): "none: the --seeds seeds",
    ("table2", "--out"): "none: print only",
}


def default(command: str, flag: str) -> Any:
    """The default of ``flag`` (e.g. ``"--k"``) in ``indiquad command``."""
    own = PER_COMMAND.get(command, {})
    if flag in own:
        return own[flag]
    if flag in SHARED:
        return SHARED[flag]
    raise KeyError(f"no default for {command} {flag}")


def shown(command: str, flag: str) -> str:
    """The default as ``--help`` and the README print it."""
    if (command, flag) in CONDITIONAL:
        return CONDITIONAL[(command, flag)]
    v = default(command, flag)
    return f"{v:g}" if isinstance(v, float) else str(v)
