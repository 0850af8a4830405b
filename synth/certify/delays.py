"""The verdict of a joint against its extra delay: ``robot.uncertainty.delay_samples``.

A sampled joint with ``robot.uncertainty.delay_samples: N`` must stay absolutely stable if the
loop runs up to ``N`` whole samples later than ``controller.delay_s`` says (docs/problem-format.md).
:func:`certify_joint` certifies the stated delay and each of the ``N`` later ones through
:func:`synth.certify.joint.certify_design` (so ``check``, ``solve``'s final check and the
baselines agree), and :func:`delayed` is the joint the optimizer designs against: the stated
delay plus ``N`` samples.  A continuous joint, or ``N = 0``, is certified exactly as stated.
"""

from __future__ import annotations

from dataclasses import replace

from synth.certify.joint import certify_design
from synth.certify.verdict import Verdict
from synth.model.twoport import Gains, Plant, plants
from synth.spec.problem import Joint

__all__ = ["certify_joint", "delayed", "extra_delays"]


def extra_delays(joint: Joint) -> int:
    """``robot.uncertainty.delay_samples`` for a sampled joint, 0 for a continuous one.

    Parameters
    ----------
    joint : Joint

    Returns
    -------
    int
    """
    return int(joint.robot.uncertainty.delay_samples) if joint.controller.rate_hz is not None else 0


def delayed(joint: Joint, samples: int | None = None) -> Joint:
    """``joint`` with ``controller.delay_s`` longer by ``samples`` whole samples (default its
    ``robot.uncertainty.delay_samples``); unchanged when that is 0 or the joint is continuous.

    Parameters
    ----------
    joint : Joint
    samples : int, optional
        Extra whole samples; default :func:`extra_delays`.

    Returns
    -------
    Joint
    """
    n = extra_delays(joint) if samples is None else int(samples)
    c = joint.controller
    if n == 0 or c.rate_hz is None:
        return joint
    return joint.model_copy(update={"controller": c.model_copy(update={"delay_s": (c.delay_samples + n) / c.rate_hz})})


def certify_joint(joint: Joint, gains: Gains, box: list[Plant] | None = None) -> tuple[Verdict, Joint]:
    """The verdict for ``gains`` over the robot box at the stated delay and each extra sample of
    ``robot.uncertainty.delay_samples``.

    Parameters
    ----------
    joint : Joint
    gains : Gains
    box : list of Plant, optional
        Default ``plants(joint)``.

    Returns
    -------
    verdict : Verdict
        The first failing verdict (its message then names the extra delay), else the one with
        the smallest normalised margin.
    at : Joint
        ``joint`` with the delay of that verdict (where a witness is searched).

    Raises
    ------
    ValueError
        ``w0`` outside ``(0, π·rate_hz)`` for a sampled loop.
    """
    box = plants(joint) if box is None else box
    best: tuple[Verdict, Joint] | None = None
    for n in range(extra_delays(joint) + 1):
        v = certify_design(box, gains, joint.controller, n)
        if not v.absolutely_stable:
            if n:
                v = replace(v, message=f"with {n} extra sample{'s' if n > 1 else ''} of delay "
                                       f"(robot.uncertainty.delay_samples): {v.message}")
            return v, delayed(joint, n)
        if best is None or v.margin < best[0].margin:
            best = (v, delayed(joint, n))
    assert best is not None
    return best
