"""Complex arithmetic on ``(re, im)`` pairs of CasADi expressions (SX or MX, scalars or vectors).

CasADi's symbolic types are real; the NLP (:mod:`synth.optimize.nlp`) carries every complex
quantity of the model as a pair of real expressions and combines them with these four.
"""

from __future__ import annotations

from typing import Any

__all__ = ["add", "div", "mul", "scale"]

Pair = tuple[Any, Any]


def mul(a: Pair, b: Pair) -> Pair:
    """``a·b``.

    Parameters
    ----------
    a, b : tuple
        ``(re, im)`` pairs.

    Returns
    -------
    tuple
    """
    return a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]


def add(*zs: Pair) -> Pair:
    """``Σ z``.

    Parameters
    ----------
    *zs : tuple
        ``(re, im)`` pairs.

    Returns
    -------
    tuple
    """
    return sum(z[0] for z in zs), sum(z[1] for z in zs)


def scale(c: Any, a: Pair) -> Pair:
    """``c·a`` for a real ``c``.

    Parameters
    ----------
    c : real expression
    a : tuple
        An ``(re, im)`` pair.

    Returns
    -------
    tuple
    """
    return c * a[0], c * a[1]


def div(a: Pair, b: Pair) -> Pair:
    """``a/b = a·conj(b)/|b|²``.

    Parameters
    ----------
    a, b : tuple
        ``(re, im)`` pairs.

    Returns
    -------
    tuple
    """
    den = b[0] * b[0] + b[1] * b[1]
    return (a[0] * b[0] + a[1] * b[1]) / den, (a[1] * b[0] - a[0] * b[1]) / den
