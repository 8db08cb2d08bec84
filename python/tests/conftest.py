"""Shared fixtures: the CLI binary (for the cross-interface checks) and the repository."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import List

import pytest

REPO = Path(__file__).resolve().parents[2]


def _find_cli() -> Path:
    env = os.environ.get("RESETSHAPE_CLI")
    if env:
        return Path(env)
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / "resetshape"
        if p.is_file():
            return p
    found = shutil.which("resetshape")
    if found:
        return Path(found)
    return Path()


class Cli:
    """Runs the `resetshape` command line (the same library, another interface)."""

    def __init__(self, path: Path):
        self.path = path

    def run(self, args: List[str], cwd: Path) -> str:
        out = subprocess.run(
            [str(self.path), *args],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=600,
        )
        if out.returncode != 0:
            raise AssertionError(f"resetshape {' '.join(args)} failed: {out.stderr}")
        return out.stdout

    def json(self, args: List[str], cwd: Path):
        return json.loads(self.run(args, cwd))


@pytest.fixture(scope="session")
def cli() -> Cli:
    path = _find_cli()
    if not path.is_file():
        if os.environ.get("CI"):
            pytest.fail("the resetshape CLI was not found (set RESETSHAPE_CLI)")
        pytest.skip("the resetshape CLI was not found (cargo build, or set RESETSHAPE_CLI)")
    return Cli(path)


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def p621_design():
    import resetshape

    return resetshape.design(resetshape.Problem.p621())
