"""pytest configuration: tests run against the *installed* indiquad wheel.

``--import-mode=importlib`` (pyproject) keeps the source tree off ``sys.path``; this file
adds only ``tests/`` itself so that the independent reference implementation in
``tests/reference`` can be imported.
"""

from __future__ import annotations

import pathlib
import sys

_TESTS = pathlib.Path(__file__).resolve().parent
if str(_TESTS) not in sys.path:
    sys.path.insert(0, str(_TESTS))

import indiquad  # noqa: E402


def load_example(name: str) -> object:
    """``examples/<name>.py`` imported as a module (the examples are scripts, not a package)."""
    import importlib.util

    path = _TESTS.parent / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def pytest_report_header(config: object) -> str:
    return f"indiquad {indiquad.__version__} from {pathlib.Path(indiquad.__file__).parent}"

