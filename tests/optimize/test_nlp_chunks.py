"""The chunk layout of the objective's band points and the slot rounding (synth.optimize.nlp_chunks)."""

from __future__ import annotations

import numpy as np
import pytest

from synth.optimize.nlp_chunks import BAND_CHUNK, BAND_CHUNK_FEW, FEW_CORNERS, SLOT_CHUNK, band_layout, slots


@pytest.mark.parametrize("corners", [1, 16])
@pytest.mark.parametrize("nb,ne", [(1, 1), (7, 3), (BAND_CHUNK, 2), (BAND_CHUNK + 1, 3), (2 * BAND_CHUNK + 3, 1), (120, 4),
                                   (BAND_CHUNK_FEW + 1, 2)])
def test_every_band_point_of_every_environment_sits_once_in_the_chunks(nb: int, ne: int, corners: int) -> None:
    lay = band_layout(nb, ne, corners)
    most = BAND_CHUNK if corners > FEW_CORNERS else BAND_CHUNK_FEW
    assert lay.length <= most and lay.per_env * lay.length >= nb
    assert lay.band_index.shape == lay.valid.shape == (lay.length, lay.per_env * ne)
    flat_band = lay.band_index.ravel(order="F")
    flat_env = np.repeat(lay.env_index, lay.length)
    flat_valid = lay.valid.ravel(order="F")
    e, b = np.divmod(np.arange(ne * nb), nb)
    assert np.array_equal(flat_band[lay.row_of_err], b)
    assert np.array_equal(flat_env[lay.row_of_err], e)
    assert np.all(flat_valid[lay.row_of_err] == 1.0)
    assert flat_valid.sum() == ne * nb                    # the rest is padding, weighted 0
    assert len(np.unique(lay.row_of_err)) == ne * nb


def test_slots_are_whole_chunks() -> None:
    assert slots(1) == SLOT_CHUNK
    assert slots(SLOT_CHUNK) == SLOT_CHUNK
    assert slots(SLOT_CHUNK + 1) == 2 * SLOT_CHUNK
    assert slots(174) % SLOT_CHUNK == 0 and 174 <= slots(174) < 174 + SLOT_CHUNK
