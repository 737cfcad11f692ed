"""Fixtures for the segmentation tests: the synthetic table-top frame of `_segment_synth`."""

from __future__ import annotations

import pytest
from _segment_synth import make_table_scene


@pytest.fixture(scope="session")
def table_scene():
    return make_table_scene()
