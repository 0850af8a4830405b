"""Warm starts of a sweep: the gains of the nearest finished point, per joint.

Points are compared in a normalised input space: each numeric swept input is put on ``[0, 1]``
over the sweep's values (log scale when all of them are positive and span more than 10×), and
only points with the same non-numeric inputs ("the same structure") are neighbours.  Only
verified rows (status ``optimal`` or ``optimal_inaccurate``, finite gains) can be a start.

The driver sends the starts with each task (``task["starts"]``: joint name → the seven gains,
SI); whether a start is used is the optimizer's decision (:mod:`synth.sweep.worker`).
"""

from __future__ import annotations

import math
from typing import Any

from synth.spec.problem import GAIN_NAMES
from synth.spec.sweep import Point, Sweep
from synth.sweep.outcome import OK

__all__ = ["Neighbours"]


def _number(v: Any) -> float | None:
    """``v`` as a float when it is a real number (not a bool), else None."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v) if math.isfinite(v) else None


class Neighbours:
    """Finished points' gains, and the nearest of them to a new point.

    Parameters
    ----------
    sweep : Sweep
        The sweep whose points are compared.
    """

    def __init__(self, sweep: Sweep) -> None:
        self.scales: dict[str, tuple[bool, float, float]] = {}   # column -> (log, lo, span)
        for col in sweep.input_columns:
            vals = [_number(p.inputs.get(col)) for p in sweep.points]
            if not vals or any(v is None for v in vals):
                continue
            nums = [v for v in vals if v is not None]
            log = min(nums) > 0 and max(nums) > 10 * min(nums)
            t = [math.log(v) for v in nums] if log else nums
            self.scales[col] = (log, min(t), (max(t) - min(t)) or 1.0)
        self.done: dict[tuple[str, tuple[Any, ...]], list[tuple[tuple[float, ...], int, dict[str, float]]]] = {}

    def _place(self, point: Point) -> tuple[tuple[Any, ...], tuple[float, ...]]:
        """(structure, normalised coordinates) of ``point``."""
        structure = tuple(sorted((k, repr(v)) for k, v in point.inputs.items() if k not in self.scales))
        coords = []
        for col, (log, lo, span) in self.scales.items():
            v = float(point.inputs[col])
            coords.append(((math.log(v) if log else v) - lo) / span)
        return structure, tuple(coords)

    def coordinates(self, point: Point) -> tuple[float, ...]:
        """The normalised coordinates of ``point`` (its numeric swept inputs on ``[0, 1]``).

        Parameters
        ----------
        point : Point

        Returns
        -------
        tuple of float
        """
        return self._place(point)[1]

    def distance(self, point: Point) -> float:
        """Squared normalised distance from ``point`` to the nearest finished point with its structure.

        Parameters
        ----------
        point : Point

        Returns
        -------
        float
            ``inf`` when no such point has finished with a verified design.
        """
        structure, coords = self._place(point)
        return min((sum((a - b) ** 2 for a, b in zip(c[0], coords)) for (_, s), cands in self.done.items()
                    if s == structure for c in cands), default=math.inf)

    def add(self, point: Point, rows: list[dict[str, Any]]) -> None:
        """Remember the verified designs of a finished point.

        Parameters
        ----------
        point : Point
            The finished point.
        rows : list of dict
            Its result rows (one per joint).
        """
        structure, coords = self._place(point)
        for r in rows:
            gains = {n: r.get(n) for n in GAIN_NAMES}
            if r.get("status") not in OK or not all(isinstance(g, float) and math.isfinite(g) for g in gains.values()):
                continue
            self.done.setdefault((str(r["joint"]), structure), []).append((coords, point.index, gains))

    def starts(self, point: Point, joints: tuple[str, ...] | list[str]) -> dict[str, dict[str, float]]:
        """The gains of the nearest finished point with the same structure, per joint.

        Parameters
        ----------
        point : Point
            The point about to be solved.
        joints : sequence of str
            Joint names of the sweep's base problem.

        Returns
        -------
        dict
            Joint name → gains (``k, w0, …, b_c``); joints without a finished neighbour are absent.
            Ties are broken by the lower point index (deterministic).
        """
        structure, coords = self._place(point)
        out = {}
        for j in joints:
            cands = self.done.get((j, structure))
            if cands:
                best = min(cands, key=lambda c: (sum((a - b) ** 2 for a, b in zip(c[0], coords)), c[1]))
                out[j] = dict(best[2])
        return out
