"""Every `spurgear` command line the README and docs/ show parses as written: its
subcommand, flags and values exist and are well formed (argparse's own checks), so that a
reader who copies it is not told "required: --out" or "unrecognized arguments".

Fenced and indented command blocks, and inline `spurgear ...` spans that carry a flag;
usage synopses (with [...], A|B, RUN, N placeholders or ...) are left out.

The slow smoke test runs each line as written, its sizes made small (``_SMALL``,
``_ADD``), in a fresh layout per page: it exits 0, changes no file of the fresh layout
unless it carries ``--force``, and creates only what git ignores. A line whose ``--out``
is a published run of the layout (the command that made ``runs/results/fe_rim``, say)
must be refused, naming ``--force``, with nothing changed; a ``train`` line whose run
folder an earlier line of the page made finds that run moved aside (a reader trains
into a new folder), so that each line is run as a reader would run it.
"""

from __future__ import annotations

import hashlib
import re
import shlex
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest

from gear_env.cli import _build_parser

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
_PLACEHOLDER = re.compile(r"\[|\||\.\.\.|\*|\b[A-Z][A-Z_]*\b|<")


def _lines() -> list:
    found = []
    for page in PAGES:
        text = page.read_text()
        # (each fence opens and closes its own block: a ```toml block is not a shell one)
        fenced = re.findall(r"(?ms)^```([\w-]*)\n(.*?)^```", text)
        blocks = [body for lang, body in fenced if lang in ("", "bash", "sh", "console")]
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


# ------------------------------------------------------------------ the lines, run

#: Sizes that make each documented line a smoke run (flag -> small value); flags a line
#: does not carry are added where the command has them.
_SMALL = {
    "--timesteps": "512",
    "--episodes": "2",
    "--trials": "2",
    "--seeds": "0:2",
    "--points": "3",
}
_ADD: dict[str, list[tuple[str, ...]]] = {
    "train": [("--timesteps", "512"), ("--n-envs", "2")],
    "evaluate": [("--steps", "16")],
    "benchmark": [("--quick",), ("--entries", "ppo_full_state")],
    "tune": [("--timesteps", "512"), ("--n-envs", "2"), ("--eval-freq", "256")],
    "speed-sweep": [("--settle", "2"), ("--measure", "2")],
    "sweep": [("--duration", "0.02")],
    "reproduce": [("--duration", "0.02"), ("--quiet",)],
    "stiffness": [("--fe-refine", "0.4")],
}


def _small(line: str) -> list[str]:
    """The arguments of ``line`` at smoke-test sizes (an axis of a sweep: two values)."""
    argv = shlex.split(line)[1:]
    for i, token in enumerate(argv[:-1]):
        if token in _SMALL:
            argv[i + 1] = _SMALL[token]
        elif token == "--axis":
            name, _, grid = argv[i + 1].partition("=")
            low, high, _ = grid.split(":")
            argv[i + 1] = f"{name}={low}:{high}:2"
    added = [] if argv[:2] == ["tune", "confirm"] else _ADD.get(argv[0], [])  # (the search's)
    for group in added:
        if group[0] not in argv:
            argv += list(group)
    return argv


def _unique(lines: list) -> list:
    """Each line once (a line shown on several pages runs on the first), with its page."""
    seen: dict[str, Any] = {}
    for p in lines:
        page = p.id.split(":")[0]
        seen.setdefault(p.values[0], pytest.param(page, p.values[0], id=p.id))
    return list(seen.values())


def _digests(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file() and ".lock" not in p.name
    }


@pytest.fixture(scope="module")
def checkouts(tmp_path_factory):
    """Per page, a directory laid out like a fresh clone for its commands (the
    hyperparameter files, the benchmark tables and a copy of the published results,
    which the lines read), in which the page's lines run in their order."""
    made: dict[str, dict[str, Any]] = {}

    def checkout(page: str) -> dict[str, Any]:
        if page not in made:
            root = tmp_path_factory.mktemp(page.replace(".", "_"))
            shutil.copytree(ROOT / "agents" / "hyperparams", root / "agents" / "hyperparams")
            for spec in ("benchmark.toml", "benchmark_v2.toml"):
                shutil.copy2(ROOT / "agents" / spec, root / "agents" / spec)
            shutil.copytree(ROOT / "runs" / "results", root / "runs" / "results")
            digests = _digests(root)
            made[page] = {"root": root, "digests": digests, "fresh": dict(digests), "lines": 0}
        return made[page]

    return checkout


@pytest.mark.slow
@pytest.mark.e2e
@pytest.mark.xdist_group("ray")
@pytest.mark.parametrize(("page", "line"), _unique(LINES))
def test_a_documented_command_line_runs_at_small_sizes(page, line, checkouts, monkeypatch, capsys):
    """Every documented line runs as written (sizes made small) in a fresh layout; one
    without --force changes no file of the fresh layout (the published tables and
    models are replaced only when asked), and what it creates git ignores."""
    from gear_env.cli import main

    checkout = checkouts(page)
    root = checkout["root"]
    monkeypatch.chdir(root)
    argv = _small(line)
    forced = "--force" in argv or "--overwrite" in argv
    out = argv[argv.index("--out") + 1] if "--out" in argv[:-1] else None
    published = out is not None and any(k.startswith(f"{out}/") for k in checkout["fresh"])
    checkout["lines"] += 1
    if argv[0] == "train":
        folder = Path(out or "runs/agent")
        if folder.exists() and not published:  # an earlier line's run: a new folder
            folder.rename(folder.with_name(f"{folder.name}.line-{checkout['lines']}"))
    code = main(argv)
    if published and not forced:  # the command that made a published run: refused
        assert code == 2 and "--force" in capsys.readouterr().err, argv
    else:
        assert code == 0, argv
    after = _digests(root)
    if not forced:
        before = checkout["digests"]  # (a forced line before may have replaced some)
        changed = [k for k in checkout["fresh"] if after.get(k) != before.get(k)]
        assert not changed, f"{line!r} replaced {changed[:5]}"
    created = sorted(set(after) - set(checkout["digests"]))
    if created:  # what a run leaves is ignored by git, so a clone stays clean
        found = subprocess.run(
            ["git", "-C", str(ROOT), "check-ignore", "--no-index", "--stdin"],
            input="\n".join(created),
            capture_output=True,
            text=True,
        ).stdout.split()
        assert sorted(found) == created, f"{line!r} left {sorted(set(created) - set(found))}"
    checkout["digests"] = after
