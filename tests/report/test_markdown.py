"""The Markdown renderer (synth.report.markdown)."""

from __future__ import annotations

import re
from pathlib import Path


def test_markdown_report_links_its_figures(reports: dict[str, Path]) -> None:
    md = reports["md"].read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(links) >= 3
    for link in links:
        assert not link.startswith(("http", "/"))
        png = (reports["md"].parent / link).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert "| coupling stiffness k | 1000 N/m | 10 N/cm |" in md
    assert "```c\n" in md and "**Verified.**" in md
