"""Runs a sweep of placements of the default seam on a Dask cluster, and the same sweep locally,
and checks that both give exactly the same speeds.

    python examples/dask_sweep.py                      # a LocalCluster of 2 worker processes
    python examples/dask_sweep.py --workers 4 --grid 5
    python examples/dask_sweep.py --scheduler tcp://scheduler-host:8786   # an existing cluster

Each Dask task is one chunk of scenarios planned by :func:`redplan.sweep` on the worker (in Rust,
with the GIL released); scenarios travel to the workers pickled (they pickle as their JSON text).
For a real cluster, every worker needs the same redplan wheel installed (``pip install
./crates/redplan-py``, or the wheel from ``maturin build --release``), and the client reaches the
scheduler at the address ``dask scheduler`` prints (start workers with ``dask worker ADDRESS``).
Needs ``pip install "dask[distributed]"``; pandas is optional (``--frame`` prints a DataFrame).
"""

from __future__ import annotations

import argparse
import functools
import time
from typing import Any, Sequence

import redplan


def placements(grid: int, radius: float = 0.2) -> list[redplan.Scenario]:
    """The default 5 mm circle placed on a ``grid`` x ``grid`` square of side 2 ``radius``
    around the base (placements the arm cannot reach are left out)."""
    base = redplan.Scenario.default()
    out = []
    for iy in range(grid):
        for ix in range(grid):
            x = -radius + 2 * radius * ix / max(grid - 1, 1)
            y = -radius + 2 * radius * iy / max(grid - 1, 1)
            path = dict(base.path, center=[x, y])
            scenario = base.copy()
            try:
                scenario.path = path
            except redplan.ScenarioError:
                continue  # out of reach
            scenario.name = f"circle at ({x:.3f}, {y:.3f}) m"
            out.append(scenario)
    return out


def dask_sweep(
    client: Any,
    scenarios: Sequence[redplan.Scenario],
    planner: str = "global",
    chunk: int = 1,
    **settings: Any,
) -> list[dict[str, Any]]:
    """:func:`redplan.sweep` on a Dask cluster: the scenarios in chunks of ``chunk``, one task
    per chunk, each planned on one thread of its worker (Dask spreads the chunks). Returns the
    records in the order of ``scenarios``, with ``index`` counted over all of them."""
    chunks = [list(scenarios[i : i + chunk]) for i in range(0, len(scenarios), chunk)]
    # redplan.sweep itself is the task: every worker imports it from its own redplan.
    task = functools.partial(redplan.sweep, planner=planner, workers=1, **settings)
    futures = client.map(task, chunks, pure=False)
    records: list[dict[str, Any]] = []
    for part in client.gather(futures):
        for record in part:
            record["index"] = len(records)
            records.append(record)
    return records


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--scheduler", help="address of an existing Dask scheduler (default: a LocalCluster)"
    )
    parser.add_argument(
        "--workers", type=int, default=2, help="worker processes of the LocalCluster"
    )
    parser.add_argument("--grid", type=int, default=3, help="placements per side of the square")
    parser.add_argument("--planner", default="global")
    parser.add_argument(
        "--frame", action="store_true", help="print the records as a pandas DataFrame"
    )
    args = parser.parse_args()

    from dask.distributed import Client, LocalCluster

    scenarios = placements(args.grid)
    print(f"{len(scenarios)} placements, {args.planner} planner")
    cluster = None
    if args.scheduler:
        client = Client(args.scheduler)
    else:
        cluster = LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=":0",
        )
        client = Client(cluster)
    try:
        started = time.perf_counter()
        remote = dask_sweep(client, scenarios, args.planner)
        remote_time = time.perf_counter() - started
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    started = time.perf_counter()
    local = redplan.sweep(scenarios, planner=args.planner)
    local_time = time.perf_counter() - started

    for r in remote:
        speed = "none" if r["speed"] is None else f"{r['speed']:.4f} m/s"
        print(f"{r['scenario']:<28} {speed}")
    same = [r["speed"] for r in remote] == [r["speed"] for r in local]
    print(f"dask {remote_time:.2f} s, local {local_time:.2f} s; same speeds: {same}")
    if args.frame:
        import pandas

        print(pandas.DataFrame(local))
    if not same:
        raise SystemExit("the Dask sweep and the local sweep disagree")


if __name__ == "__main__":
    main()
