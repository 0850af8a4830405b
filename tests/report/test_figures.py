"""Report figures (synth.report.figures): captions quote the metrics table's numbers."""

from __future__ import annotations


import numpy as np


# 3. captions read the table's numbers ---------------------------------------------------------------------------

def _free_pair() -> dict[str, dict[str, np.ndarray]]:
    t = np.linspace(0, 2, 400)
    f = np.where(t < 0.5, 3.0, 1.0) * np.sin(2 * np.pi * t)  # a large start-up transient
    run = {"t": t, "x_m": 1e-3 * np.sin(t), "x_s": 1e-3 * np.sin(t), "f_h": f, "f_cm": f, "f_cs": f}
    return {"compensated": run, "uncompensated": dict(run)}


def test_free_space_caption_quotes_the_metrics_table() -> None:
    from synth.report.figures import experiment

    pair = _free_pair()
    naive = float(np.sqrt(np.mean(pair["compensated"]["f_h"] ** 2)))
    fig = experiment("free-space", pair, {"compensated": {"hand_force_rms_N": 0.8712},
                                          "uncompensated": {"hand_force_rms_N": 1.234}})
    assert "compensated 0.871 N, uncompensated 1.23 N" in fig.caption
    assert f"{naive:.3g} N" not in fig.caption
    bare = experiment("free-space", pair)  # no metrics: no number of the figure's own
    assert " N" not in bare.caption.split("(2 s)")[1]
