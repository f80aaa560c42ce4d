"""The spurgear command line."""

import json

import pytest

from gear_env.cli import main


def test_simulate_prints_metrics_and_writes_a_run(tmp_path, capsys):
    out = tmp_path / "one"
    assert (
        main(["simulate", "--duration", "0.05", "--contact-ratio", "1.7056", "--out", str(out)])
        == 0
    )
    text = capsys.readouterr().out
    assert "dynamic_factor" in text and "y1_ptp" in text
    assert (out / "y1.png").stat().st_size > 10_000
    info = json.loads((out / "metrics.json").read_text())
    assert info["metrics"]["contact_ratio"] == 1.7056
    # A second run into the same directory is refused, not mixed.
    assert main(["simulate", "--duration", "0.05", "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err


def test_simulate_reports_bad_input(capsys):
    assert main(["simulate", "--duration", "0.01", "--contact-ratio", "0.5"]) == 2
    assert "contact_ratio must be at least 1" in capsys.readouterr().err


def test_params_file(tmp_path, capsys, paper):
    path = tmp_path / "p.toml"
    paper.save(path)
    assert main(["simulate", "--duration", "0.01", "--params", str(path)]) == 0
    assert "static_mesh_force" in capsys.readouterr().out


def test_help_lists_subcommands(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "simulate" in capsys.readouterr().out
