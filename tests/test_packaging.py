"""The wheel ships its stubs and py.typed, the stubs match the native module, and the
package is the installed one."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import indiquad


def test_imported_from_site_packages() -> None:
    assert "site-packages" in pathlib.Path(indiquad.__file__).resolve().parts


def test_py_typed_and_stub_shipped() -> None:
    pkg = pathlib.Path(indiquad.__file__).parent
    assert (pkg / "py.typed").is_file()
    assert (pkg / "_core.pyi").is_file()


def test_stubs_match_native_module(tmp_path: pathlib.Path) -> None:
    """mypy's stubtest compares _core.pyi with the compiled module at run time."""
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "indiquad._core", "--ignore-missing-stub"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_package_type_checks_strict(tmp_path: pathlib.Path) -> None:
    """The installed package passes mypy --strict (stubs included)."""
    r = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-incremental", "-p", "indiquad"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stdout + r.stderr
