"""Helpers shared by the organised-path tests on generated scenes."""

from __future__ import annotations

import numpy as np


def part_of(synth, ex, p) -> tuple[str, float]:
    """The generated part most of ``p``'s points lie on, and that share."""
    lab = synth.labels[ex.labels == p.id]
    lab = lab[lab >= 0]
    counts = np.bincount(lab, minlength=len(synth.parts))
    return synth.parts[int(counts.argmax())], float(counts.max() / max(len(lab), 1))
