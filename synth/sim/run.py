"""Time-domain simulation of one joint of the teleoperator (docs/problem-format.md, ``scenarios``).

:func:`simulate` is the API (a problem, gains and a scenario by name or mapping);
:func:`run` simulates a validated scenario on a joint.  The pieces live beside this module:
the model and its discretisation in :mod:`synth.sim.assemble`, the compiled loop in
:mod:`synth.sim.kernel`, the intended hand motion in :mod:`synth.sim.motion`, the resolution of
joint, gains and scenario in :mod:`synth.sim.inputs`, the record in :mod:`synth.sim.trace` and
the paper's experiments in :mod:`synth.sim.experiments`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Sequence

import numpy as np

from synth.certify.zoh import Branch
from synth.model.twoport import Gains
from synth.sim import kernel as K
from synth.sim.assemble import assemble
from synth.sim.inputs import resolve_gains, resolve_scenario, select_joint
from synth.sim.metrics import trace_metrics
from synth.sim.motion import intended_motion
from synth.sim.trace import Trace
from synth.spec.problem import Joint, Problem
from synth.spec.scenario import ScenarioSpec

__all__ = ["run", "simulate"]


def simulate(problem: Problem, gains: Any = None, scenario: Any = None, joint: str | Joint | None = None,
             compensation: bool | None = None) -> Trace:
    """Time-domain run of one joint (docs/problem-format.md).

    Parameters
    ----------
    problem : Problem, or a problem YAML path or mapping
        The problem.
    gains : Gains, dict, path to result.json, or None
        None uses ``controller.gains`` of the joint.
    scenario : str, dict, ScenarioSpec or None
        A scenario name (the problem's ``scenarios:``, then the built-ins ``rubber-band`` and
        ``free-space``), a scenario mapping, or None for the joint's first scenario (else
        ``rubber-band``).
    joint : str or Joint, optional
        Joint name for a several-joint problem (default the first).
    compensation : bool, optional
        Overrides the scenario's ``compensation``.

    Returns
    -------
    Trace
    """
    if not isinstance(problem, Problem):
        from synth.spec.load import load_problem

        problem = load_problem(problem)
    j = select_joint(problem, joint)
    spec = resolve_scenario(problem, j, scenario)
    if compensation is not None:
        spec = spec.model_copy(update={"compensation": bool(compensation)})
    return run(j, resolve_gains(gains, j), spec)


def run(joint: Joint, gains: Gains, spec: ScenarioSpec,
        branches: tuple[Sequence[Branch], Sequence[Branch]] = ((), ())) -> Trace:
    """Simulate the validated scenario ``spec`` on ``joint`` with ``gains``.

    Parameters
    ----------
    joint : Joint
        The joint (simulated at its nominal plant).
    gains : Gains
        The controller gains, SI units.
    spec : ScenarioSpec
        The validated scenario.
    branches : (sequence of Branch, sequence of Branch)
        Branches of the hand and of the environment (:class:`synth.certify.zoh.Branch`; a
        sampled witness's terminations carry them).

    Returns
    -------
    Trace
        With ``metrics`` filled by :func:`synth.sim.metrics.trace_metrics`.
    """
    ki = assemble(joint, gains, spec, branches)
    n_steps, h = ki.n_steps, ki.h
    t = np.arange(n_steps + 1) * h
    xd = intended_motion(spec.operator, t)
    vd = np.diff(xd) / h
    x0 = ki.initial_state(spec, float(xd[0]))
    # np.empty, not np.full: the kernel fills the rows chunk by chunk, so a run of 10⁷ steps does
    # not spend seconds touching a GB of memory in one uninterruptible call before it starts
    out = np.empty((n_steps, K.N_COLUMNS))
    done = K.loop(ki.ad, ki.bd, ki.y, ki.lo, ki.hi, xd, vd, x0, ki.n_sub, ki.sampled, ki.delay, ki.ctrl, ki.fr,
                  ki.ctl_a, ki.ctl_b, ki.ctl_c, ki.ctl_d, ki.xi0, out)
    out[done:] = np.nan  # the steps after a divergence
    cols = {name: out[:, i] for i, name in enumerate(K.COLUMNS)}
    # the kernel holds ẋ_d at its slope over each step; report f_h and v_d with the
    # instantaneous intended velocity at the sample time (central difference)
    v_now = np.gradient(xd, h)[:-1]
    jump = spec.hand.damping * (v_now - cols["v_d"])
    da = jump / (ki.masses["m_m"] + spec.hand.mass)
    cols["a_m"] = cols["a_m"] + da
    cols["f_h"] = cols["f_h"] + jump - spec.hand.mass * da
    cols["v_d"] = v_now
    info = ki.info()
    info.update(diverged=bool(done < n_steps), compensated=spec.compensation, gains=ki.gains.as_dict(),
                compiled=K.COMPILED)
    tr = Trace(t=t[:-1], scenario=spec, joint=joint.name, info=info, **cols)
    return replace(tr, metrics=trace_metrics(tr))
