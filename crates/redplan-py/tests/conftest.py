"""Shared fixtures: the CLI binary to compare against, a few quick plans, and the check of a
returned dict against its type in redplan.types."""

from __future__ import annotations

import os
import shutil
from collections import defaultdict
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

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


class Conforms:
    """Checks values against the types of redplan.types (the few forms they use) and records
    which keys of each TypedDict it has seen."""

    def __init__(self) -> None:
        self.seen: dict[str, set[str]] = defaultdict(set)

    def __call__(self, value: Any, hint: Any, where: str = "value") -> None:
        origin = get_origin(hint)
        if isinstance(hint, type) and issubclass(hint, dict) and hasattr(hint, "__required_keys__"):
            assert isinstance(value, dict), (where, value)
            fields = get_type_hints(hint)
            keys = set(value)
            assert hint.__required_keys__ <= keys, (where, hint.__required_keys__ - keys)
            assert keys <= set(fields), (where, keys - set(fields))
            self.seen[hint.__name__].update(keys)
            for key in keys:
                self(value[key], fields[key], f"{where}[{key!r}]")
        elif origin is Union:
            errors = []
            for option in get_args(hint):
                try:
                    self(value, option, where)
                    return
                except AssertionError as e:
                    errors.append(e)
            raise AssertionError(where, value, hint, errors)
        elif origin is Literal:
            assert value in get_args(hint), (where, value, hint)
        elif origin is list:
            assert isinstance(value, list), (where, value)
            (item,) = get_args(hint)
            for k, x in enumerate(value):
                self(x, item, f"{where}[{k}]")
        elif hint is type(None):
            assert value is None, (where, value)
        elif hint in (int, float):
            # JSON writes every float with a point, so a float never arrives as an int.
            assert type(value) is hint, (where, value, hint)
        else:
            assert isinstance(value, hint), (where, value, hint)


@pytest.fixture(scope="session")
def conforms() -> Conforms:
    return Conforms()
