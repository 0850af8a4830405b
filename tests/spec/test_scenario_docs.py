"""README.md and docs/problem-format.md document every scenario motion and environment with all its parameters.

Compared with the pydantic models of :mod:`synth.spec.scenario` (the code is the reference): each
motion of ``MOTIONS`` and each environment of ``ENVIRONMENT_TYPES`` has a table row naming every
one of its fields, and each row names a model that exists.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from synth.spec import scenario as S
from helpers import REPO as ROOT


DOCS = [ROOT / "README.md", ROOT / "docs" / "problem-format.md"]
# a spring's name and weight matter only in a problem's environments list (the objective), not in a run
NOT_IN_A_RUN = {"spring": {"name", "weight"}}


def _row(text: str, key: str) -> str:
    """The first table row whose first cell names ``key`` (``| `sine` …``, ``| spring (`type: spring` …``)."""
    for line in text.splitlines():
        cells = line.split("|")
        if line.startswith("|") and len(cells) > 2 and re.search(rf"`(type: )?{key}`", cells[1]):
            return line
    raise AssertionError(f"no table row for {key!r}")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_motion_is_documented_with_its_parameters(doc: Path) -> None:
    text = doc.read_text(encoding="utf-8")
    assert set(S.MOTIONS) == set(S._MOTION_MODELS)
    for motion, model in S._MOTION_MODELS.items():
        row = _row(text, motion)
        missing = [f for f in model.model_fields if f != "motion" and f"`{f}`" not in row]
        assert not missing, f"{doc.name}: motion {motion} lacks {missing}: {row}"


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_environment_is_documented_with_its_parameters(doc: Path) -> None:
    text = doc.read_text(encoding="utf-8")
    assert set(S.ENVIRONMENT_TYPES) == set(S._ENV_MODELS)
    for kind, model in S._ENV_MODELS.items():
        row = _row(text, kind)
        fields = set(model.model_fields) - {"type"} - (NOT_IN_A_RUN.get(kind, set()) if doc.name == "README.md" else set())
        missing = sorted(f for f in fields if f"`{f}`" not in row)
        assert not missing, f"{doc.name}: environment {kind} lacks {missing}: {row}"
    assert "free space" in _row(text, "none")


def test_the_row_finder_fails_on_an_undocumented_motion() -> None:
    with pytest.raises(AssertionError, match="no table row for 'spiral'"):
        _row((ROOT / "README.md").read_text(encoding="utf-8"), "spiral")
