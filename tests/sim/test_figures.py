"""The simulation figures (synth.sim.figures) show positions in display units."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synth import units
from synth.spec.load import load_problem

from helpers import REPO


PSM = REPO / "problems" / "davinci_psm.yaml"


def test_simulation_figures_show_positions_in_mm(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.figure

    from synth.model.twoport import joint_gains
    from synth.sim.figures import experiment_figure, trace_figure
    from synth.sim.run import resolve_scenario, run

    p = load_problem(PSM)
    j = p.joints[0]
    spec = resolve_scenario(p, j, "rubber-band").model_copy(update={"duration_s": 0.05})
    tr = run(j, joint_gains(j), spec)
    saved: list[matplotlib.figure.Figure] = []
    original = matplotlib.figure.Figure.savefig

    def keep(self: matplotlib.figure.Figure, *args: object, **kwargs: object) -> None:
        saved.append(self)
        original(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    experiment_figure("rubber-band", {"compensated": tr, "uncompensated": tr}, tmp_path / "e.png")
    trace_figure(tr, tmp_path / "t.png")
    exp, trace = saved
    assert [ax.get_xlabel() for ax in exp.axes] == ["master position (mm)", "slave position (mm)"]
    np.testing.assert_array_equal(exp.axes[0].lines[0].get_xdata(), units.mm(tr.x_m))
    assert trace.axes[0].get_ylabel() == f"position ({units.unit('position')})" == "position (mm)"
    np.testing.assert_array_equal(trace.axes[0].lines[1].get_ydata(), units.mm(tr.x_m))
