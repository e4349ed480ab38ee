"""Reference trajectories.

Any object with a method ``flat_output(t: float) -> FlatOutput`` (and optionally a
``lap_time_s`` attribute) can be flown by :func:`indiquad.simulate`; :class:`Lissajous` is
evaluated natively (and the flight then runs without the GIL).
"""

from __future__ import annotations

from ._core import Lissajous

__all__ = ["Lissajous"]
