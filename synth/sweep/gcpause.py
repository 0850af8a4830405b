"""The forkserver's first import: the cyclic garbage collector is paused while the server imports.

Local sweep workers are forked from a forkserver that imports what the points need
(:func:`synth.sweep.server.preload_modules`): ~70 000 objects (numpy, pydantic, CasADi, synth)
whose allocation runs the collector a hundred times for nothing, ~0.03 s of the server's start,
which every sweep waits for.  Imported first in a server started by
:func:`synth.sweep.server.start_server` (which sets :data:`ENV` for it), this module pauses the
collector; :mod:`synth.sweep.preload`, the server's last import, resumes it and freezes what was
loaded (:func:`resume`), as the :mod:`gc` documentation advises before forking: the workers'
collections then never touch the inherited objects.  Anywhere else importing it does nothing.
"""

from __future__ import annotations

import gc
import os

__all__ = ["ENV", "PAUSED", "resume"]

ENV = "SYNTH_SWEEP_FORKSERVER"
"""Set to ``1`` in the environment the forkserver starts with (removed from it here at once, so
no worker or process it starts inherits it)."""

PAUSED = os.environ.pop(ENV, None) == "1" and gc.isenabled()
"""True in a forkserver whose imports run with the collector paused by this module."""

if PAUSED:
    gc.disable()


def resume() -> None:
    """Resume the collector paused at this module's import, freezing every object alive now.

    Does nothing when this module paused nothing (any process but a sweep's forkserver).
    """
    global PAUSED
    if PAUSED:
        PAUSED = False
        gc.freeze()
        gc.enable()
