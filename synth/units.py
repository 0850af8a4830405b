"""Display units: the one table that turns synth's SI values into the units people read.

Everything inside synth is SI (N/m, rad/s, kg, m, s).  Tables, reports and figures show

==============  =========  ==========  =========================================
quantity        SI         display     conversion
==============  =========  ==========  =========================================
``stiffness``   N/m        N/cm        ``k / 100``
``frequency``   rad/s      Hz          ``w / (2 pi)``
``position``    m          mm          ``1e3 · x``  (every position, every figure)
``time``        s          ms          ``1e3 · t``
``fraction``    1          %           ``100 · r``
==============  =========  ==========  =========================================

and an inertia feed-forward in kg also as a percentage of the arm's mass
(:func:`percent_of`: ``100 · m_ff / m``).  Each conversion is written once, as
``value * numerator / denominator`` with exact factors, so a value converts identically
wherever it is shown.  Values may be floats or numpy arrays (this module imports no numpy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Union

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    Value = Union[float, NDArray[np.float64]]
else:
    Value = Any

__all__ = ["DISPLAY", "DisplayUnit", "number", "hz", "label", "mm", "ms", "n_per_cm", "percent", "percent_of", "to_display",
           "unit"]


@dataclass(frozen=True)
class DisplayUnit:
    """How one quantity is shown.

    Attributes
    ----------
    si : str
        The SI unit synth computes in.
    unit : str
        The unit shown.
    numerator, denominator : float
        ``display = si_value * numerator / denominator``.
    """

    si: str
    unit: str
    numerator: float = 1.0
    denominator: float = 1.0

    def convert(self, value: Value) -> Value:
        """``value`` (SI) in the display unit.

        Parameters
        ----------
        value : float or ndarray
            In :attr:`si`.

        Returns
        -------
        float or ndarray
            In :attr:`unit`, same shape.
        """
        return value * self.numerator / self.denominator


DISPLAY: dict[str, DisplayUnit] = {
    "stiffness": DisplayUnit("N/m", "N/cm", 1.0, 100.0),
    "frequency": DisplayUnit("rad/s", "Hz", 1.0, 2 * math.pi),
    "position": DisplayUnit("m", "mm", 1e3, 1.0),
    "time": DisplayUnit("s", "ms", 1e3, 1.0),
    "fraction": DisplayUnit("1", "%", 100.0, 1.0),
}
"""Quantity name → its :class:`DisplayUnit` (the table above)."""


def _entry(quantity: str) -> DisplayUnit:
    try:
        return DISPLAY[quantity]
    except KeyError:
        raise ValueError(f"unknown quantity {quantity!r}; known: {', '.join(DISPLAY)}") from None


def to_display(value: Value, quantity: str) -> tuple[Value, str]:
    """An SI value in its display unit, and that unit.

    Parameters
    ----------
    value : float or ndarray
        In SI units.
    quantity : {"stiffness", "frequency", "position", "time", "fraction"}
        What ``value`` measures (a key of :data:`DISPLAY`).

    Returns
    -------
    (float or ndarray, str)
        For example ``to_display(1000.0, "stiffness") == (10.0, "N/cm")``.

    Raises
    ------
    ValueError
        For an unknown quantity.
    """
    entry = _entry(quantity)
    return entry.convert(value), entry.unit


def unit(quantity: str) -> str:
    """The display unit of ``quantity`` (``"mm"`` for ``"position"``).

    Parameters
    ----------
    quantity : str
        A key of :data:`DISPLAY`.

    Returns
    -------
    str
        The unit text.
    """
    return _entry(quantity).unit


def label(text: str, quantity: str) -> str:
    """An axis or column label: ``label("master position", "position") == "master position (mm)"``.

    Parameters
    ----------
    text : str
        What is shown.
    quantity : str
        A key of :data:`DISPLAY`.

    Returns
    -------
    str
        ``"<text> (<unit>)"``.
    """
    return f"{text} ({unit(quantity)})"


def n_per_cm(k: Value) -> Value:
    """Stiffness in N/cm from N/m: ``k / 100``.

    Parameters
    ----------
    k : float or ndarray
        N/m.

    Returns
    -------
    float or ndarray
        N/cm.
    """
    return DISPLAY["stiffness"].convert(k)


def hz(w: Value) -> Value:
    """Frequency in Hz from rad/s: ``w / (2 pi)``.

    Parameters
    ----------
    w : float or ndarray
        rad/s.

    Returns
    -------
    float or ndarray
        Hz.
    """
    return DISPLAY["frequency"].convert(w)


def mm(x: Value) -> Value:
    """Position in mm from m: ``1e3 · x``.

    Parameters
    ----------
    x : float or ndarray
        m.

    Returns
    -------
    float or ndarray
        mm.
    """
    return DISPLAY["position"].convert(x)


def ms(t: Value) -> Value:
    """Time in ms from s: ``1e3 · t``.

    Parameters
    ----------
    t : float or ndarray
        s.

    Returns
    -------
    float or ndarray
        ms.
    """
    return DISPLAY["time"].convert(t)


def percent(ratio: Value) -> Value:
    """A dimensionless ratio in %: ``100 · ratio``.

    Parameters
    ----------
    ratio : float or ndarray
        1 = 100 %.

    Returns
    -------
    float or ndarray
        %.
    """
    return DISPLAY["fraction"].convert(ratio)


def percent_of(value: Value, reference: float) -> Value:
    """``value`` as a percentage of ``reference``: ``100 · value / reference``.

    Used for an inertia feed-forward as a share of the arm's mass (``m_s_ff`` in % of ``m_s``).

    Parameters
    ----------
    value : float or ndarray
        Same unit as ``reference`` (kg).
    reference : float
        Non-zero.

    Returns
    -------
    float or ndarray
        %.
    """
    return 100 * value / reference


def number(x: Any, digits: int = 4) -> str:
    """A value for a table cell: ``digits`` significant digits, a list element by element, ``—`` for None.

    Parameters
    ----------
    x : float, int, list, None or other
        A number, a range ``[lo, hi]`` (e.g. a damping range of the sensitivity table), None.
    digits : int
        Significant digits.

    Returns
    -------
    str
        ``"0.45"``, ``"[0.45, 0.6]"``, ``"—"``; anything else as ``str(x)``.
    """
    if x is None:
        return "—"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(number(v, digits) for v in x) + "]"
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return f"{x:.{digits}g}"
    return str(x)
