"""The order a warm sweep solves its points in, and which worker lane takes which (:class:`Lanes`).

A warm start comes from the nearest finished point (:mod:`.warm`), so the points are visited along
a path whose consecutive points are neighbours (:func:`path_order`): a grid in boustrophedon
order (each swept input's values by size, the faster-varying inputs running back and forth, so
each step changes one input by one grid value), samples along a greedy nearest-neighbour tour.
With several workers the path is cut into one contiguous segment per lane: each lane starts at
its segment's head and walks on, its previous point being the new point's nearest finished one;
a lane whose segment is done takes the far end (the tail) of another lane's segment — the one
whose nearest finished point is closest, then the longest — so no worker idles while points are
left and the last points still start next to finished ones.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

from synth.spec.sweep import Point, Sweep

__all__ = ["MAX_TOUR", "Lanes", "path_order"]

MAX_TOUR = 4096
"""Samples up to this many are ordered by a nearest-neighbour tour (O(n²)); more keep their draw order."""


def _rank(values: list[Any]) -> dict[str, int]:
    """Position of each distinct value (by ``repr``): by size when all are real numbers, else in file order."""
    distinct = list({repr(v): v for v in values}.values())
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in distinct):
        distinct.sort()
    return {repr(v): i for i, v in enumerate(distinct)}


def _snake(digits: tuple[int, ...], sizes: tuple[int, ...]) -> int:
    """Position of grid cell ``digits`` on the boustrophedon path through a grid of ``sizes``."""
    if not digits:
        return 0
    rest = math.prod(sizes[1:])
    inner = _snake(digits[1:], sizes[1:])
    return digits[0] * rest + (inner if digits[0] % 2 == 0 else rest - 1 - inner)


def path_order(sweep: Sweep, points: Sequence[Point], coords: Callable[[Point], tuple[float, ...]]) -> list[Point]:
    """``points`` in the order along which each is next to the one before.

    Parameters
    ----------
    sweep : Sweep
        The sweep the points belong to (its grid, or its samples).
    points : sequence of Point
        The points to order (all of the sweep's, or those left to solve).
    coords : callable
        Normalised coordinates of a point (:meth:`synth.sweep.warm.Neighbours.coordinates`), for samples.

    Returns
    -------
    list of Point
        A grid in boustrophedon order over the value ranks; samples along a nearest-neighbour tour
        from the lowest-indexed point (draw order beyond :data:`MAX_TOUR` points).
    """
    pts = list(points)
    if sweep.spec.grid is not None:
        grid = sweep.spec.grid
        ranks = {path: _rank(values) for path, values in grid.items()}
        sizes = tuple(len(r) for r in ranks.values())

        def position(p: Point) -> tuple[int, int]:
            digits = tuple(ranks[path].get(repr(p.inputs.get(path)), 0) for path in grid)
            return _snake(digits, sizes), p.index

        return sorted(pts, key=position)
    if len(pts) > MAX_TOUR or len(pts) < 3:
        return sorted(pts, key=lambda p: p.index)
    import numpy as np

    xy = np.array([coords(p) for p in pts], dtype=float).reshape(len(pts), -1)
    left = np.ones(len(pts), dtype=bool)
    at = min(range(len(pts)), key=lambda i: pts[i].index)
    out = []
    for _ in range(len(pts)):
        out.append(pts[at])
        left[at] = False
        if not left.any():
            break
        d = ((xy - xy[at]) ** 2).sum(axis=1)
        d[~left] = np.inf
        at = int(np.argmin(d))   # ties: the first in the given order
    return out


class Lanes:
    """Points to solve, cut into one contiguous segment of the path per lane.

    Parameters
    ----------
    path : sequence of Point
        The points in path order (:func:`path_order`).
    lanes : int
        Tasks in flight at once (one per worker slot).
    nearest : callable
        Distance from a point to its nearest finished point (``inf`` when there is none), used to
        choose which lane's tail a lane with nothing left takes.
    """

    def __init__(self, path: Sequence[Point], lanes: int, nearest: Callable[[Point], float]) -> None:
        n, k = len(path), max(1, lanes)
        bounds = [round(i * n / k) for i in range(k + 1)]
        self.segments = [deque(path[bounds[i]:bounds[i + 1]]) for i in range(k)]
        self.retry: deque[Point] = deque()
        self.nearest = nearest

    def __len__(self) -> int:
        return len(self.retry) + sum(len(s) for s in self.segments)

    def put_back(self, point: Point) -> None:
        """Solve ``point`` again, before anything else (its worker died).

        Parameters
        ----------
        point : Point
        """
        self.retry.append(point)

    def retried_first(self) -> bool:
        """True when the next point taken is one put back (it goes alone in its task)."""
        return bool(self.retry)

    def take(self, lane: int, size: int = 1) -> list[Point]:
        """Up to ``size`` points for ``lane``: a put-back point alone, else the next of its own
        segment, else the tail of another's.

        Parameters
        ----------
        lane : int
            The lane whose task just finished (or that has not started).
        size : int
            Points wanted (a chunk of cheap points).

        Returns
        -------
        list of Point
            Empty when nothing is left.
        """
        if self.retry:
            return [self.retry.popleft()]
        own = self.segments[lane % len(self.segments)]
        if own:
            return [own.popleft() for _ in range(min(size, len(own)))]
        others = [s for s in self.segments if s]
        if not others:
            return []
        seg = min(others, key=lambda s: (self.nearest(s[-1]), -len(s)))
        return [seg.pop() for _ in range(min(size, len(seg)))]
