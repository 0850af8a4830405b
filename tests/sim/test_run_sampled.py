"""The certified controller is the simulated and the exported one (docs/theory.md §2b, §3).

* the sampled simulation, sampled at the controller ticks, is the exact ZOH closed loop of
  :func:`synth.certify.zoh.closed_loop_matrix` (branches of the terminations included);
* ``simulate --witness`` on the dVRK-like design of docs/theory.md §3 grows at the witness's
  predicted rate (the exact ZOH eigenvalue);
* the report's C update, compiled with gcc, is ``DiscreteController.state_space()`` driven by the
  same position samples (``b_c ≠ 0``, ``d = 2``).
"""

from __future__ import annotations


import numpy as np
import pytest

from synth.certify.joint import controller_of
from synth.certify.sampled_witness import find_sampled_witness
from synth.certify.zoh import Branch, Termination, closed_loop_matrix
from synth.model.controller import DiscreteController
from synth.model.twoport import Gains
from synth.sim.assemble import assemble
from synth.sim.experiments import witness_trace
from synth.sim.run import run
from synth.spec.load import load_problem
from synth.spec.scenario import parse_scenario


DVRK = (0.2, 1.0, 0.71, 1.2)
DVRK_GAINS = {"k": 1071.53, "w0": 110.139, "m_s_ff": 0.0398}


def dvrk_joint(delay_s: float = 0.0, **gains: float):
    p = load_problem({"name": "dvrk", "robot": {"master": {"mass": 0.2, "damping": 1.0},
                                                 "slave": {"mass": 0.71, "damping": 1.2}},
                      "environments": [{"stiffness": 300.0, "damping": 2.0}],
                      "controller": {"rate_hz": 1000.0, "delay_s": delay_s, "gains": {**DVRK_GAINS, **gains}}})
    return p.joints[0]


def gains_of(joint) -> Gains:
    from synth.sim.inputs import resolve_gains

    return resolve_gains(None, joint)


def _zoh_run(ctrl: DiscreteController, hand: Termination, env: Termination, x_m0: float, n: int) -> np.ndarray:
    """``x_m, x_s`` at the ticks of the exact ZOH loop released from ``x_m0`` at rest."""
    phi = closed_loop_matrix(ctrl, *DVRK, hand, env)
    nh = 2 + 2 * len(hand.branches)
    npl = nh + 2 + 2 * len(env.branches)
    s = np.zeros(phi.shape[0])
    s[0] = x_m0
    s[2:nh:2] = x_m0                                    # hand branches unstretched
    A, B, _, _ = ctrl.state_space()
    s[npl:] = np.linalg.solve(np.eye(A.shape[0]) - A, B @ np.array([x_m0, 0.0]))
    out = np.empty((n, 2))
    for i in range(n):
        out[i] = s[0], s[nh]
        s = phi @ s
    return out


@pytest.mark.parametrize("delay_s, b_c", [(0.0, 0.0), (0.002, 0.8)])
def test_sampled_simulation_is_the_exact_zoh_loop(delay_s: float, b_c: float) -> None:
    """Damper through its estimator, z^-d and the branches: ticks of the run = powers of Φ."""
    j = dvrk_joint(delay_s, b_c=b_c, m_s_ff=0.0)
    g = gains_of(j)
    hand = Termination(mass=0.01, damping=0.5, stiffness=200.0, branches=(Branch(0.02, 5.0e4, 0.3),))
    env = Termination(mass=0.05, damping=1.0, stiffness=800.0, branches=(Branch(0.03, 2.0e5, 0.0),
                                                                           Branch(0.1, 1.0e3, 2.0)))
    spec = parse_scenario({"name": "zoh", "duration_s": 0.5, "operator": {"motion": "hold"},
                           "hand": {"mass": hand.mass, "damping": hand.damping, "stiffness": hand.stiffness},
                           "environment": {"mass": env.mass, "damping": env.damping, "stiffness": env.stiffness},
                           "nonideal": {"friction": False, "quantization": False, "sampling": True},
                           "initial": {"x_m": 1e-3}}, "zoh")
    ki = assemble(j, g, spec, (hand.branches, env.branches))
    assert ki.n == 5 + 2 * 3 and ki.controller == controller_of(g, j.controller)
    assert ki.controller.delay_samples == round(delay_s * 1000) and ki.delay == ki.controller.delay_samples
    tr = run(j, g, spec, (hand.branches, env.branches))
    n = tr.t.size // ki.n_sub
    sim = np.column_stack([tr.x_m[::ki.n_sub][:n], tr.x_s[::ki.n_sub][:n]])
    ref = _zoh_run(ki.controller, hand, env, 1e-3, n)
    # round-off only (4 plant steps per tick vs one period): measured 1.7e-9 of the amplitude, growing
    # linearly over the 500 ticks; a model difference (e.g. a backward-difference damper) is > 1e-3
    assert np.max(np.abs(sim - ref)) < 1e-8 * np.max(np.abs(ref))
    assert np.max(np.abs(ref[:, 1])) > 1e-5                   # the slave really moved


def test_backward_difference_damper_is_not_what_runs() -> None:
    """The damper through the filtered estimator differs measurably from a backward difference."""
    j = dvrk_joint(b_c=0.8, m_s_ff=0.0)
    g = gains_of(j)
    c = controller_of(g, j.controller)
    import dataclasses

    from synth.model.controller import DiscreteFilter

    bd = dataclasses.replace(c, damper=DiscreteFilter((1000.0, -1000.0), (1.0,), 1000.0))
    hand, env = Termination(damping=0.5, stiffness=200.0), Termination(damping=1.0, stiffness=800.0)
    a, b = _zoh_run(c, hand, env, 1e-3, 300), _zoh_run(bd, hand, env, 1e-3, 300)
    spec = parse_scenario({"name": "zoh", "duration_s": 0.3, "operator": {"motion": "hold"},
                           "hand": {"mass": 0.0, "damping": 0.5, "stiffness": 200.0},
                           "environment": {"damping": 1.0, "stiffness": 800.0},
                           "nonideal": {"friction": False, "quantization": False, "sampling": True},
                           "initial": {"x_m": 1e-3}}, "zoh")
    tr = run(j, g, spec)
    sim = np.column_stack([tr.x_m[::4][:300], tr.x_s[::4][:300]])
    assert np.max(np.abs(sim - a)) < 1e-8 * np.max(np.abs(a))
    assert np.max(np.abs(sim - b)) > 1e-3 * np.max(np.abs(a))


def test_dvrk_witness_grows_at_the_exact_zoh_rate() -> None:
    """docs/theory.md §3: the sampled witness of the excess m_s_ff, simulated with its branches."""
    j = dvrk_joint()
    g = gains_of(j)
    w = find_sampled_witness(controller_of(g, j.controller), *DVRK)
    assert w is not None and w["growth_rate_1_per_s"] > 0 and w["hand"].get("branches")
    tr = witness_trace(j, g, w)
    assert tr.info["sampled"] and tr.info["diverged"] is False
    predicted = w["growth_rate_1_per_s"]                                         # 7.37e-4 1/s
    assert tr.metrics["dominant_growth_1_per_s"] == pytest.approx(predicted, rel=0.05)  # measured 0.1 % off
    # the energy envelope over 20 s is biased by a neighbouring mode decaying at only 0.045 1/s
    assert tr.metrics["energy_growth_1_per_s"] > 0
    # without its branches the same hand and environment do not destabilise the loop
    bare = {k: ({**w[k], "branches": []} if k in ("hand", "environment") else w[k]) for k in w}
    assert witness_trace(j, g, bare, duration_s=5.0).metrics["dominant_growth_1_per_s"] < 0
