"""Every `spurgear` command line the README and docs/ show parses as written: its
subcommand, flags and values exist and are well formed (argparse's own checks), so that a
reader who copies it is not told "required: --out" or "unrecognized arguments".

Fenced and indented command blocks, and inline `spurgear ...` spans that carry a flag;
usage synopses (with [...], A|B, RUN, N placeholders or ...) are left out.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from gear_env.cli import _build_parser

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
_PLACEHOLDER = re.compile(r"\[|\||\.\.\.|\*|\b[A-Z][A-Z_]*\b|<")


def _lines() -> list:
    found = []
    for page in PAGES:
        text = page.read_text()
        blocks = re.findall(r"```(?:bash|sh|console)?\n(.*?)```", text, re.DOTALL)
        candidates = [
            line.split("#")[0].strip()
            for block in blocks
            for line in block.replace("\\\n", " ").splitlines()
        ]
        candidates += re.findall(r"(?m)^    (spurgear [^\n]*)$", text)
        inline = re.findall(r"`(spurgear [^`]+)`", text)
        # an inline span that names a flag of a subcommand (it ends in the flag) is prose
        spans = [c.replace("\n", " ") for c in inline if "--" in c]
        candidates += [c for c in spans if not c.split()[-1].startswith("--")]
        for line in candidates:
            line = line.split("#")[0].strip()
            if line.startswith("spurgear ") and not _PLACEHOLDER.search(line[len("spurgear") :]):
                found.append(pytest.param(line, id=f"{page.name}: {line[:60]}"))
    return found


LINES = _lines()


def test_the_docs_show_command_lines():
    assert len(LINES) >= 20


@pytest.mark.parametrize("line", LINES)
def test_a_documented_command_line_parses(line, capsys):
    parser = _build_parser()
    try:
        parser.parse_args(shlex.split(line)[1:])
    except SystemExit as exc:
        if exc.code == 0:  # --help
            return
        pytest.fail(f"{line!r} does not parse: {capsys.readouterr().err.strip()} ({exc.code})")
