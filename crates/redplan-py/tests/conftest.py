"""Shared fixtures: the CLI binary to compare against and a few quick plans."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

import redplan

REPO_ROOT = Path(__file__).resolve().parents[3]


def _candidate_binaries() -> list[Path]:
    names = []
    target = os.environ.get("CARGO_TARGET_DIR")
    roots = [Path(target)] if target else []
    roots.append(REPO_ROOT / "target")
    for root in roots:
        for profile in ("release", "debug"):
            names.append(root / profile / "redplan")
    return names


@pytest.fixture(scope="session")
def redplan_bin() -> Path:
    """The `redplan` CLI: $REDPLAN_BIN, else target/{release,debug}/redplan, else on PATH."""
    explicit = os.environ.get("REDPLAN_BIN")
    if explicit:
        path = Path(explicit)
        if not path.is_file():
            pytest.fail(f"REDPLAN_BIN={explicit} is not a file")
        return path
    for path in _candidate_binaries():
        if path.is_file():
            return path
    found = shutil.which("redplan")
    if found:
        return Path(found)
    pytest.fail(
        "the redplan CLI was not found: build it with `cargo build --release --bin redplan` "
        "or set REDPLAN_BIN"
    )


@pytest.fixture(scope="session")
def default_scenario() -> redplan.Scenario:
    return redplan.Scenario.default()


@pytest.fixture(scope="session")
def pinv_plan(default_scenario: redplan.Scenario) -> redplan.Plan:
    return redplan.plan(default_scenario, "pinv")


@pytest.fixture(scope="session")
def fixed_plan(default_scenario: redplan.Scenario) -> redplan.Plan:
    return redplan.plan(default_scenario, "fixed")
