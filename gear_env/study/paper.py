"""The paper's published numbers: its sweep and its Tables 2 and 3.

Transcribed from the paper the package implements, *Effect of contact ratio on spur
gears using model-based analysis and simulation* (README.md). Table 2 prints 9.95 x 10^9
and 9.56 x 10^9 for the maximum stiffness at eps = 1.8856 and 1.9456, where Table 3 has
10^8 and the neighbours are 1.02e9 and 1.09e9: read as 10^8 (flagged in
:data:`TABLE_2_ERRATA`).
"""

from __future__ import annotations

from gear_env.model.paper import CONTACT_RATIOS, MESH_FREQUENCIES
from gear_env.support.validation import InputError

__all__ = [
    "CONTACT_RATIOS",
    "MESH_FREQUENCIES",
    "TABLE_2",
    "TABLE_2_ERRATA",
    "TABLE_3",
    "published_table",
]


#: Table 2 (570 Hz): contact ratio -> (min, max) tooth stiffness, N/m, errata applied.
TABLE_2: dict[float, tuple[float, float]] = {
    1.6456: (5.52e8, 1.11e9),
    1.7056: (5.24e8, 1.08e9),
    1.7656: (4.92e8, 1.04e9),
    1.8256: (4.67e8, 1.02e9),
    1.8856: (4.43e8, 9.95e8),
    1.9456: (3.97e8, 9.56e8),
    2.0056: (8.52e8, 1.09e9),
    2.0656: (8.15e8, 1.36e9),
    2.1256: (7.97e8, 1.35e9),
}
#: Entries of Table 2 corrected from the print: contact ratio -> printed max, N/m.
TABLE_2_ERRATA: dict[float, float] = {1.8856: 9.95e9, 1.9456: 9.56e9}

#: Table 3 (833 Hz): contact ratio -> (min, max) tooth stiffness, N/m.
TABLE_3: dict[float, tuple[float, float]] = {
    1.6456: (5.52e8, 1.11e9),
    1.7056: (5.52e8, 1.08e9),
    1.7656: (5.52e8, 1.04e9),
    1.8256: (5.52e8, 1.02e9),
    1.8856: (5.52e8, 9.95e8),
    1.9456: (5.52e8, 9.56e8),
    2.0056: (5.52e8, 1.09e9),
    2.0656: (5.52e8, 1.36e9),
    2.1256: (5.52e8, 1.35e9),
}


def published_table(mesh_frequency: float) -> dict[float, tuple[float, float]]:
    """The paper's stiffness table at 570 Hz (Table 2) or 833 Hz (Table 3)."""
    if mesh_frequency == 570.0:
        return TABLE_2
    if mesh_frequency == 833.0:
        return TABLE_3
    raise InputError(f"the paper publishes tables at 570 and 833 Hz only, not {mesh_frequency!r}")
