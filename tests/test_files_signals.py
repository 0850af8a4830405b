"""synth.files.signals_held: SIGINT waits until the block is over, so a temporary file created
by atomic_target is named before an interrupt can strike, and removed by its clean-up."""

from __future__ import annotations

import os
import signal
import tempfile
from pathlib import Path

import pytest

import synth.files as files


def test_an_interrupt_inside_the_block_arrives_after_it() -> None:
    steps: list[str] = []
    with pytest.raises(KeyboardInterrupt):
        with files.signals_held():
            os.kill(os.getpid(), signal.SIGINT)
            steps.append("block finished")
        steps.append("after the block")          # never reached: the interrupt lands on leaving the block
    assert steps == ["block finished"]


def test_an_interrupt_while_the_temporary_file_is_created_leaves_nothing(tmp_path: Path,
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """SIGINT sent from inside mkstemp (the file exists, its name not yet returned): no .tmp is left."""
    real = tempfile.mkstemp

    def interrupted_mkstemp(*args: object, **kw: object) -> tuple[int, str]:
        out = real(*args, **kw)                    # type: ignore[call-overload]
        os.kill(os.getpid(), signal.SIGINT)
        return out

    monkeypatch.setattr(files.tempfile, "mkstemp", interrupted_mkstemp)
    with pytest.raises(KeyboardInterrupt):
        with files.atomic_target(tmp_path / "part.parquet") as tmp:
            tmp.write_bytes(b"x")
    assert list(tmp_path.iterdir()) == []
