"""The operating grid of the paper the package implements: its contact ratios and mesh
frequencies.

The sweep every layer refers to (the study reproduces it; the design task offers its
designs). The paper's published tables are study data (:mod:`gear_env.study.paper`).
"""

from __future__ import annotations

__all__ = ["CONTACT_RATIOS", "MESH_FREQUENCIES"]

#: The paper's contact ratios, 1.6456 to 2.1256 in steps of 0.06.
CONTACT_RATIOS: tuple[float, ...] = tuple(round(1.6456 + 0.06 * i, 4) for i in range(9))
#: The paper's mesh frequencies, Hz.
MESH_FREQUENCIES: tuple[float, ...] = (570.0, 833.0)
