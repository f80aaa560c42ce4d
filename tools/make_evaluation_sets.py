"""Write gear_env/data/evaluation_sets_v2.toml from gear_env.envs.set_design.

    python tools/make_evaluation_sets.py [--check]

The file is frozen data: rewrite it only with a new set version (the distributions or
the sizes changed); ``--check`` exits 1 if the file differs from what the design gives.
"""

from __future__ import annotations

import sys
from pathlib import Path

from gear_env.envs.set_design import render

PATH = Path(__file__).resolve().parents[1] / "gear_env" / "data" / "evaluation_sets_v2.toml"

if __name__ == "__main__":
    text = render()
    if "--check" in sys.argv[1:]:
        sys.exit(0 if PATH.read_text() == text else 1)
    if PATH.exists():
        sys.exit(f"{PATH} exists: it is frozen; remove it first to write a new version")
    PATH.write_text(text)
    print(f"wrote {PATH}")
