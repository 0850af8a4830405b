"""The HTML renderer (synth.report.html): self-contained, renders in a headless browser."""

from __future__ import annotations

import hashlib
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest


from helpers import REPO


PROBLEM = REPO / "problems" / "davinci_psm.yaml"
CHROMIUM = Path("/usr/bin/chromium")


def test_html_report_is_self_contained(reports: dict[str, Path]) -> None:
    page = reports["html"].read_text()
    assert page.startswith("<!DOCTYPE html>")
    assert "http://" not in page and "https://" not in page
    refs = re.findall(r"""(?:src|href)\s*=\s*["']([^"']*)["']""", page, flags=re.I)
    assert refs, "expected embedded figures and anchors"
    for ref in refs:
        assert ref.startswith(("data:image/png;base64,", "#")), ref
    assert not re.search(r"<script|<link|@import|url\(", page, flags=re.I)
    assert page.count("data:image/png;base64,") >= 3      # Bode, errors, margins
    for text in ("10 N/cm", "12 Hz", "0.13 % of m_s", "paper rules (14)", "no feed-forward",
                 "Certificate", "sampled-data, exact, any passive termination", "Discrete-time implementation", "void control_update", "Reproducibility",
                 hashlib.sha256(PROBLEM.read_bytes()).hexdigest()):
        assert text in page, text


@pytest.mark.skipif(not CHROMIUM.exists(), reason="/usr/bin/chromium not installed (apt-get install chromium)")
def test_html_renders_in_headless_chromium(reports: dict[str, Path], tmp_path: Path) -> None:
    import matplotlib.image as mpimg

    shot = tmp_path / "shot.png"
    cmd = [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--disable-dev-shm-usage", f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={shot}",
           "--window-size=1280,2000", reports["html"].resolve().as_uri()]
    subprocess.run(cmd, capture_output=True, timeout=120)
    assert shot.exists(), "chromium wrote no screenshot"
    img = mpimg.imread(str(shot))[..., :3]
    assert img.shape[:2] == (2000, 1280)
    q = np.round(img * 255).astype(np.uint8).reshape(-1, 3)
    non_white = np.mean(np.any(q < 245, axis=1))
    colours = len(np.unique(q[:, 0].astype(np.int32) << 16 | q[:, 1].astype(np.int32) << 8 | q[:, 2]))
    assert non_white > 0.05 and colours > 500, (non_white, colours)
    # the left margin is white and the text column is not: the page is laid out, not blank or black
    assert np.mean(img[:, :60]) > 0.97 and np.mean(img[:, 200:900]) < 0.97
