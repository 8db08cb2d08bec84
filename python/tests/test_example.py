"""The example runs and writes its three figures (needs matplotlib)."""

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "p621.py"


def test_the_p621_example_prints_table2_and_saves_the_plots(tmp_path):
    out = subprocess.run(
        [sys.executable, str(EXAMPLE), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert "Robust linear design (Proposition 1)" in out.stdout
    # The summary table: KP and fc(1) of the robust linear loop and the paper's CgLp.
    assert "0.1303     220.0" in out.stdout
    assert "0.1645     269.0" in out.stdout
    for name in ("bode", "sensitivity", "steps"):
        assert (tmp_path / f"p621_{name}.png").stat().st_size > 10_000
