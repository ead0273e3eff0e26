"""Shared fixtures of the snake_rs tests: the repository, the paper's
scenario file and the release CLI to compare against."""

import os
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
PAPER_TOML = REPO / "configs" / "paper.toml"


@pytest.fixture(scope="session")
def repo() -> Path:
    """The repository root."""
    return REPO


@pytest.fixture(scope="session")
def paper_toml() -> Path:
    """configs/paper.toml, the paper's scenario file."""
    assert PAPER_TOML.is_file(), f"missing {PAPER_TOML}"
    return PAPER_TOML


@pytest.fixture(scope="session")
def cli() -> Path:
    """The snake-cli binary: $SNAKE_CLI, else target/release/snake-cli.

    A missing binary fails the test (it is not skipped): build it with
    `cargo build --release -p snake-cli`, as scripts/test-python.sh does.
    """
    path = Path(os.environ.get("SNAKE_CLI", REPO / "target" / "release" / "snake-cli"))
    if not path.is_file():
        found = shutil.which("snake-cli") if "SNAKE_CLI" not in os.environ else None
        if found is None:
            pytest.fail(
                f"snake-cli not found at {path}: run `cargo build --release -p snake-cli` "
                "or set SNAKE_CLI (scripts/test-python.sh does this)"
            )
        path = Path(found)
    return path
