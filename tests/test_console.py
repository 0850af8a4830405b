"""The terminal tables and summaries (synth.console)."""

from __future__ import annotations


def test_solve_summary_text_names_tracking_errors_and_runs() -> None:
    from synth.console import _simulation_text

    sim = {"inertia_cancelled": 0.5, "position_rms_m": 0.002, "force_rms_N": 0.7, "force_rms_uncompensated_N": 0.9,
           "energy_growth_1_per_s": 0.3, "diverged": False,
           "energy_growth_by_run_1_per_s": {"rubber-band compensated": -0.01, "rubber-band uncompensated": 0.3}}
    text = _simulation_text(sim)
    assert "position tracking error RMS 2 mm" in text
    assert "force tracking error RMS 0.7 N (uncompensated 0.9 N)" in text
    assert "energy growth (1/s): compensated rubber-band -0.01; uncompensated rubber-band 0.3" in text
