"""`redplan.sweep`: the same speeds as `plan` one by one and for any number of threads, infeasible
scenarios as records, bad input refused, the GIL released, a DataFrame on request, and the same
sweep on a Dask LocalCluster of two worker processes giving exactly the local speeds."""

from __future__ import annotations

import importlib.util
import pickle
import threading
import time
from types import ModuleType
from typing import Any

import pytest
from conftest import REPO_ROOT

import redplan

# The fixed-orientation planner with a light grid: a few hundredths of a second a scenario.
LIGHT: dict[str, Any] = {"eta_count": 72, "samples": 200}
# The global planner on a coarse grid with a short refinement: about as fast.
GLOBAL_LIGHT: dict[str, Any] = {
    "stages": 12,
    "eta_cells": 24,
    "deta_cells": 15,
    "controls": 5,
    "refine_iterations": 5,
    "refine_subdivisions": 4,
    "candidates": 1,
    "include_other_planners": False,
}


def placed(x: float, y: float) -> redplan.Scenario:
    scenario = redplan.Scenario.default()
    scenario.path = dict(scenario.path, center=[x, y])
    scenario.name = f"circle at ({x}, {y})"
    return scenario


@pytest.fixture(scope="module")
def scenarios() -> list[redplan.Scenario]:
    centres = [(0.25, 0.0), (0.1, 0.2), (-0.2, -0.15), (0.0, 0.3), (0.3, 0.1)]
    return [placed(x, y) for x, y in centres]


def speeds(records: list[dict[str, Any]]) -> list[float | None]:
    return [r["speed"] for r in records]


def test_records_hold_the_speeds_plan_gives_one_by_one(
    scenarios: list[redplan.Scenario],
) -> None:
    records = redplan.sweep(scenarios, planner="fixed", **LIGHT)
    assert [r["index"] for r in records] == list(range(len(scenarios)))
    assert [r["scenario"] for r in records] == [s.name for s in scenarios]
    for record, scenario in zip(records, scenarios):
        plan = redplan.plan(scenario, "fixed", **LIGHT)
        assert record["feasible"] is True
        assert record["speed"] == plan.speed
        assert record["max_torque_ratio"] == plan.certificate["max_torque_ratio"]
        assert record["elbow"] == plan.elbow
        assert record["planner"] == "fixed"
        assert record["reason"] is None
        # The speed is certified: the worst joint is at its limit (to the certificate's tolerance).
        assert 0.99 < max(record["max_torque_ratio"]) <= 1.0 + 1e-3
    # At a constant orientation the last link only translates with the hand, so its joint's
    # torque is m3 c3 times the hand's acceleration across the link, which on a circle turns
    # through every direction at v^2 / r: wherever the circle is, v = sqrt(limit3 r / (m3 c3)).
    link = scenarios[0].arm["links"][2]
    want = (link["torque_max"] * 0.005 / (link["mass"] * link["com"])) ** 0.5
    for record in records:
        assert want * (1 - 1e-3) < record["speed"] < want * (1 + 1e-3), (record["speed"], want)


def test_the_speeds_do_not_depend_on_the_number_of_workers(
    scenarios: list[redplan.Scenario],
) -> None:
    one = redplan.sweep(scenarios, planner="global", workers=1, **GLOBAL_LIGHT)
    two = redplan.sweep(scenarios, planner="global", workers=2, **GLOBAL_LIGHT)
    assert speeds(one) == speeds(two)
    # The global planner's speeds depend on the placement (unlike the fixed planner's).
    assert len(set(speeds(one))) == len(scenarios)
    for record, scenario in zip(one, scenarios):
        assert record["speed"] == redplan.plan(scenario, "global", **GLOBAL_LIGHT).speed


def test_an_infeasible_scenario_is_a_record_not_an_error(
    scenarios: list[redplan.Scenario],
) -> None:
    # In a vertical plane, joints too weak to hold the arm up: no speed is slow enough.
    weak = scenarios[0].copy()
    weak.update({"arm": {"gravity": 9.81}})
    weak.set_torque_limits([0.05, 0.05, 0.001])
    records = redplan.sweep([scenarios[0], weak], planner="fixed", **LIGHT)
    assert records[0]["feasible"] and records[0]["speed"] > 0
    assert records[1]["feasible"] is False
    assert records[1]["speed"] is None and records[1]["max_torque_ratio"] is None
    assert "no motion found" in records[1]["reason"]


def test_bad_input_is_refused_naming_it(scenarios: list[redplan.Scenario]) -> None:
    with pytest.raises(redplan.ScenarioError, match="workers"):
        redplan.sweep(scenarios, planner="fixed", workers=0)
    with pytest.raises(redplan.ScenarioError, match="planner"):
        redplan.sweep(scenarios, planner="fastest")  # type: ignore[call-overload]
    with pytest.raises(redplan.ScenarioError, match="planner.baseline.no_such_setting"):
        redplan.sweep(scenarios, planner="fixed", no_such_setting=1)
    # The paper planner cannot promise a loop: the scenario's index is named.
    periodic = scenarios[0].copy()
    periodic.update({"planner": {"periodic": True}})
    with pytest.raises(redplan.ScenarioError, match=r"scenarios\[1\]"):
        redplan.sweep([scenarios[0], periodic], planner="paper")


def test_kept_plans_pickle_and_match_the_records(scenarios: list[redplan.Scenario]) -> None:
    records = redplan.sweep(scenarios[:2], planner="fixed", keep_plans=True, **LIGHT)
    for record in records:
        plan = record["plan"]
        assert isinstance(plan, redplan.Plan) and plan.speed == record["speed"]
        back = pickle.loads(pickle.dumps(plan))
        assert back.speed == plan.speed and back.to_json_string() == plan.to_json_string()
    assert pickle.loads(pickle.dumps(scenarios[1])) == scenarios[1]
    assert "plan" not in redplan.sweep(scenarios[:1], planner="fixed", **LIGHT)[0]


def test_the_sweep_releases_the_gil(scenarios: list[redplan.Scenario]) -> None:
    """While a sweep runs in another thread, this thread keeps running Python: with the GIL held
    it would stall for the whole sweep. The sweep doubles until it lasts long enough to tell, so a
    fast machine (or a faster planner) does not make the test meaningless."""
    count = 8
    while True:
        duration, longest_stall, ticks = _sweep_beside_python(scenarios, count)
        if duration > 0.5 or count >= 1024:
            break
        count *= 2
    assert duration > 0.5, f"even {count} plans are too short to tell ({duration:.3f} s)"
    assert longest_stall < duration / 2, (longest_stall, duration, ticks)


def _sweep_beside_python(scenarios: list[redplan.Scenario], count: int) -> tuple[float, float, int]:
    """Runs a sweep of `count` plans in a thread while this thread runs Python; returns the
    sweep's duration, the longest gap between two Python iterations and their count."""
    work = [scenarios[k % len(scenarios)] for k in range(count)]
    done: dict[str, float] = {}

    def run() -> None:
        started = time.perf_counter()
        redplan.sweep(work, planner="fixed", workers=1)
        done["duration"] = time.perf_counter() - started

    thread = threading.Thread(target=run)
    thread.start()
    last = time.perf_counter()
    longest_stall = 0.0
    ticks = 0
    while thread.is_alive():
        sum(range(1000))
        now = time.perf_counter()
        longest_stall = max(longest_stall, now - last)
        last = now
        ticks += 1
    thread.join()
    return done["duration"], longest_stall, ticks


def test_as_frame_gives_a_dataframe(scenarios: list[redplan.Scenario]) -> None:
    pytest.importorskip("pandas")
    frame = redplan.sweep(scenarios[:3], planner="fixed", as_frame=True, **LIGHT)
    assert list(frame["index"]) == [0, 1, 2]
    assert {"speed", "feasible", "reason", "max_torque_ratio"} <= set(frame.columns)
    records = redplan.sweep(scenarios[:3], planner="fixed", **LIGHT)
    assert list(frame["speed"]) == speeds(records)


def load_example() -> ModuleType:
    script = REPO_ROOT / "examples" / "dask_sweep.py"
    spec = importlib.util.spec_from_file_location("dask_sweep_example", script)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_dask_local_cluster_gives_exactly_the_local_speeds(
    scenarios: list[redplan.Scenario],
) -> None:
    distributed = pytest.importorskip("dask.distributed")
    example = load_example()
    local = redplan.sweep(scenarios, planner="global", **GLOBAL_LIGHT)
    assert len(set(speeds(local))) == len(scenarios)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=":0"
    ) as cluster, distributed.Client(cluster) as client:
        remote = example.dask_sweep(client, scenarios, "global", chunk=2, **GLOBAL_LIGHT)
        # A cluster of two worker processes.
        assert len(client.scheduler_info()["workers"]) == 2
    assert [r["index"] for r in remote] == list(range(len(scenarios)))
    assert speeds(remote) == speeds(local)
    assert [r["scenario"] for r in remote] == [r["scenario"] for r in local]
    assert [r["max_torque_ratio"] for r in remote] == [r["max_torque_ratio"] for r in local]
