"""Many flights at once: :func:`simulate_many` (in Rust threads, or through any executor)."""

from __future__ import annotations

import inspect
from collections.abc import Iterable, Mapping
from concurrent.futures import Executor
from typing import Any, Union

from . import _core
from ._arrays import as_int, error
from .errors import ArgumentTypeError
from .simulation import Flight, Metrics, native_args, simulate

__all__ = ["simulate_many"]

Result = Union[Flight, Metrics]

_SIMULATE = inspect.signature(simulate)
_PENDING = RuntimeError("simulate_many: scenario not flown")  # placeholder, always replaced
# Trajectory classes that ``_core.simulate_many`` flies natively (without the GIL).
_NATIVE: tuple[type, ...] = tuple(getattr(_core, n) for n in ("Lissajous", "Polynomial") if hasattr(_core, n))


def _bind(index: int, scenario: Any) -> dict[str, Any]:
    """The scenario's arguments of :func:`simulate`, defaults filled in. An unknown key raises
    :class:`ArgumentTypeError` naming ``scenarios[index]``, the key and the known ones."""
    if not isinstance(scenario, Mapping):
        raise error(ArgumentTypeError, f"scenarios[{index}]", f"expected a dict of simulate() arguments, got {type(scenario).__name__}", scenario)
    if "trajectory" not in scenario:
        raise error(ArgumentTypeError, f"scenarios[{index}]", "needs a 'trajectory'", scenario)
    known = list(_SIMULATE.parameters)
    for key in scenario:
        if key not in known:
            raise error(ArgumentTypeError, f"scenarios[{index}].{key}", f"unknown simulate() argument (known: {', '.join(known)})", key)
    bound = _SIMULATE.bind(**scenario)
    bound.apply_defaults()
    return dict(bound.arguments)


def _native_job(a: dict[str, Any]) -> tuple[Any, ...]:
    """The ``_core.simulate`` arguments for bound :func:`simulate` arguments ``a``, prepared and
    validated by the same code as :func:`simulate`."""
    return native_args(**a)


def _wrap(raw: Any, metrics_only: bool) -> Result | BaseException:
    if isinstance(raw, BaseException):
        return raw
    return Metrics(**raw) if metrics_only else Flight(raw)


def _run_local(scenarios: list[Any], workers: int | None, metrics_only: bool) -> list[Result | BaseException]:
    """Every scenario, native ones in Rust threads, Python-trajectory ones here; exceptions are
    returned in place of results."""
    out: list[Result | BaseException] = [_PENDING] * len(scenarios)
    native: list[tuple[int, tuple[Any, ...]]] = []
    for i, sc in enumerate(scenarios):
        a = _bind(i, sc)
        if isinstance(a["trajectory"], _NATIVE):
            try:
                native.append((i, _native_job(a)))
            except Exception as exc:  # noqa: BLE001 - reported like a failed flight
                out[i] = exc
        else:
            # A Python trajectory needs the GIL at every step: flown here, one after another.
            try:
                f = simulate(**sc)
                out[i] = f.metrics if metrics_only else f
            except Exception as exc:  # noqa: BLE001 - reported like a failed flight
                out[i] = exc
    if native:
        raw = _core.simulate_many([job for _, job in native], workers, metrics_only)
        for (i, _), r in zip(native, raw):
            out[i] = _wrap(r, metrics_only)
    return out


def _run_scenario(scenario: Mapping[str, Any], metrics_only: bool) -> Result:
    """One scenario in an executor's worker (module level, so it pickles by reference)."""
    r = _run_local([scenario], 1, metrics_only)[0]
    if isinstance(r, BaseException):
        raise r
    return r


def _note(exc: BaseException, index: int) -> BaseException:
    if hasattr(exc, "add_note"):  # Python >= 3.11
        exc.add_note(f"(in scenario {index} of simulate_many)")
    return exc


def simulate_many(
    scenarios: Iterable[Mapping[str, Any]],
    workers: int | None = None,
    executor: Executor | None = None,
    metrics_only: bool = False,
    *,
    return_exceptions: bool = False,
) -> list[Any]:
    """Flies many scenarios and returns their :class:`~indiquad.Flight` logs (or only their
    :class:`~indiquad.Metrics` with ``metrics_only=True``), in scenario order.

    Each scenario is a dict of :func:`~indiquad.simulate` keyword arguments plus
    ``trajectory``, e.g. ``dict(trajectory=Lissajous(k=0.9), seed=3, duration_s=5.0)``;
    scenarios may differ in anything (seeds, trajectories, plant perturbations, gains). Every
    result is identical, bit for bit, to ``simulate(**scenario)`` (its ``.metrics`` with
    ``metrics_only``).

    ``metrics_only=True`` is the mode for sweeps: native flights then keep no log at all (the
    Table II metrics are accumulated as they fly), so they allocate nothing per step and scale
    across threads without contending for memory. A diverged flight's
    :class:`~indiquad.errors.FlightDivergedError` then carries a log with no rows, only its
    ``metrics`` up to the stop.

    * Without ``executor``: flights with a native trajectory
      (:class:`~indiquad.trajectories.Lissajous`, ``Polynomial``) run in Rust on ``workers``
      threads (None: one per CPU) with the GIL released; flights with a Python trajectory need the GIL and are
      flown one after another in this thread.
    * With ``executor``, any :class:`concurrent.futures.Executor` — a
      :class:`~concurrent.futures.ProcessPoolExecutor`, or a Dask cluster through
      ``distributed.Client(...).get_executor()`` — each scenario is submitted to it as one task
      (scenarios and results are pickled; ``workers`` is ignored).

    A scenario that fails raises the exception :func:`~indiquad.simulate` would raise (the
    first one in scenario order, after every flight has run), or, with
    ``return_exceptions=True``, takes that exception's place in the returned list.
    """
    items = list(scenarios)
    if workers is not None:
        workers = as_int("workers", workers, 1, 4096)
    if executor is not None:
        if not isinstance(executor, Executor):
            raise error(ArgumentTypeError, "executor", f"expected a concurrent.futures.Executor, got {type(executor).__name__}", executor)
        for i, sc in enumerate(items):
            _bind(i, sc)  # argument errors here, before anything is shipped
        futures = [executor.submit(_run_scenario, dict(sc), metrics_only) for sc in items]
        results: list[Any] = []
        for f in futures:
            try:
                results.append(f.result())
            except Exception as exc:  # noqa: BLE001 - a failed flight
                results.append(exc)
    else:
        results = list(_run_local(items, workers, metrics_only))
    if not return_exceptions:
        for i, r in enumerate(results):
            if isinstance(r, BaseException):
                raise _note(r, i)
    return results
