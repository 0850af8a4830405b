"""Figures of merit of a simulated run (synth.sim.metrics): energy growth per run, growth rates."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from synth.report import verdicts as V
from synth.sim.metrics import dominant_growth_rate


# 2. energy growth is per run ------------------------------------------------------------------------------------

def _stub(growth: float, env: object | None, mass: float = 0.5) -> SimpleNamespace:
    metrics = {"energy_growth_1_per_s": growth, "diverged": False, "position_rms_m": 1e-3, "force_rms_N": 0.5,
               "hand_force_rms_N": 1.0, "fit_mass_kg": mass, "fit_coulomb_N": 0.0}
    info = {"sampled": False, "rate_hz": None, "substeps": 1, "h_s": 1e-4, "friction_level": 0.0}
    return SimpleNamespace(metrics=metrics, info=info, scenario=SimpleNamespace(environment=env))


def test_energy_growth_is_given_per_run_and_per_kind() -> None:
    from synth.sim.metrics import summarise

    traces = {"rubber-band": {"compensated": _stub(-0.2, object()), "uncompensated": _stub(0.7, object())},
              "free-space": {"compensated": _stub(0.1, None, 0.2), "uncompensated": _stub(-0.3, None, 0.4)}}
    s = summarise(traces, m_s=0.5)
    assert s["energy_growth_by_run_1_per_s"] == {"rubber-band compensated": -0.2, "rubber-band uncompensated": 0.7,
                                                 "free-space compensated": 0.1, "free-space uncompensated": -0.3}
    assert s["energy_growth_compensated_1_per_s"] == 0.1  # not the 0.7 of an uncompensated run
    assert s["energy_growth_uncompensated_1_per_s"] == 0.7
    assert s["energy_growth_1_per_s"] == 0.7
    text = V.energy_growth_text(s)
    assert text == ("energy growth (1/s): compensated rubber-band -0.2, free-space 0.1; "
                    "uncompensated rubber-band 0.7, free-space -0.3")


def test_dominant_growth_rate_recovers_known_modes() -> None:
    n = np.arange(4000)
    y = np.exp(-0.002 * n) * np.cos(0.3 * n) + 5 * np.exp(-0.0001 * n) * np.cos(0.05 * n + 1) \
        + 0.5 * np.exp(0.00002 * n) * np.sin(1.1 * n)
    assert dominant_growth_rate(y, 1000.0) == pytest.approx(0.02, rel=1e-6)
    assert dominant_growth_rate(y[:50], 1000.0) != dominant_growth_rate(y[:50], 1000.0)   # too short: NaN
    assert dominant_growth_rate(np.exp(-0.001 * n), 1000.0) == pytest.approx(-1.0, rel=1e-6)
