"""Every fenced Python block of README.md and docs/*.md runs as written.

Each block runs in a fresh interpreter whose working directory is a temporary folder (so
that what it writes, ``runs/one`` or ``videos/``, lands outside the checkout) holding a
link to the published ``runs/results``, which the README's scoring snippet reads. An HTML
comment ``<!-- prints: A | B -->`` right after a block lists text its output must hold
(the numbers quoted beside it); ``<!-- snippet: slow -->`` right before a block moves it
to ``make test-all``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

#: End to end: whole commands, examples or other libraries, in subprocesses.
pytestmark = pytest.mark.e2e

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
_BLOCK = re.compile(
    r"(?P<before><!--[^>]*-->\s*\n)?```python\n(?P<code>.*?)```\n(?P<after><!-- prints:"
    r"(?P<prints>[^>]*)-->)?",
    re.DOTALL,
)


def _snippets() -> list:
    out = []
    for page in PAGES:
        for i, m in enumerate(_BLOCK.finditer(page.read_text())):
            before = m.group("before") or ""
            prints = [p.strip() for p in (m.group("prints") or "").split("|") if p.strip()]
            marks = [pytest.mark.slow] if "snippet: slow" in before else []
            name = f"{page.relative_to(ROOT)}#{i + 1}"
            out.append(pytest.param(m.group("code"), prints, id=name, marks=marks))
    return out


SNIPPETS = _snippets()


def test_the_pages_have_snippets():
    assert len(SNIPPETS) >= 6  # README's three, the guide's three


@pytest.mark.parametrize(("code", "prints"), SNIPPETS)
def test_snippet_runs_as_written(code, prints, tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "results").symlink_to(ROOT / "runs" / "results")
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONWARNINGS": "ignore"}
    run = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    for text in prints:
        assert text in run.stdout, (text, run.stdout)
