"""Throughput of `dynplat sweep`: the same sweep (default 16 cases of the operability preset:
Hs x Tp x seed = 2 x 2 x 4) on the embedded LocalCluster with 1 and with 2 workers, the
per-case start-up cost against the stepping time, and from these an estimate for a 1000-case
operability map on 64 workers.

Throughput is cases per hour and simulated seconds per wall second over the sweep, its workers
warmed first (each has imported the package and run one case of one step), so the figure is
the steady rate of a long sweep; parallel efficiency = throughput(2) / (2 throughput(1)).
Start-up per case: `import` in a fresh interpreter (once per worker), the first one-step case in
that interpreter (FMU extraction, first loads: once per worker), and a one-step case in a warm
process (instantiate, initialise, write and read the CSV, summarise: every case); stepping = the
difference of a --stop-time case and a one-step case, per simulated second. Other processes on
the machine slow single runs, so each in-process timing is the minimum of --repeat runs.
Usage: python benchmarks/sweep_throughput.py [ssp/sea.ssp] [--cases 16] [--stop-time 1]
[--workers 1,2] [--repeat 2] (run `dynplat build` first).
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dynplat_fmu.ssp.reader import read_ssp
from dynplat_fmu.sweep.engine import cluster, run_case, run_sweep
from dynplat_fmu.sweep.operability import cases as preset_cases
from dynplat_fmu.sweep.store import ResultTable

MAP_CASES, MAP_WORKERS, MAP_STOP_TIME = 1000, 64, 600.0   # the estimate's operability map: the sea scenario's 600 s
COLD = """import time, sys
t0 = time.perf_counter()
from dynplat_fmu.sweep.engine import run_case
t1 = time.perf_counter()
row = run_case(sys.argv[1], {}, float(sys.argv[2]))
print(t1 - t0, time.perf_counter() - t1, row["status"])
"""


def _minimum(run, repeat):
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        row = run()
        walls.append(time.perf_counter() - t0)
        assert row["status"] == "ok", row["error"]
    return min(walls)


def _sweep(ssp, cases, stop, h, workers, folder):
    with cluster(workers) as client:
        # warm every worker (the package imported, the FMUs extracted), as in a long sweep
        client.gather([client.submit(run_case, Path(ssp).read_bytes(), {}, h, workers=[w], pure=False)
                       for w in client.nthreads()])
        table = ResultTable(Path(folder) / f"w{workers}.parquet")
        t0 = time.perf_counter()
        report = run_sweep(client, ssp, cases, table, stop_time=stop, progress=False)
        wall = time.perf_counter() - t0
    assert report.failed == 0, table.frame()["error"].tolist()
    return wall


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("ssp", nargs="?", default="ssp/sea.ssp")
    parser.add_argument("--cases", type=int, default=16)
    parser.add_argument("--stop-time", type=float, default=1.0, help="s simulated per case")
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    with read_ssp(args.ssp, require_fmus=False) as loaded:
        h = loaded.system.step_size
    seeds = max(1, math.ceil(args.cases / 4))
    cases = preset_cases([2.0, 3.0], [7.0, 9.0], list(range(1, seeds + 1)))[:args.cases]

    cold = subprocess.run([sys.executable, "-c", COLD, args.ssp, repr(h)], capture_output=True, text=True,
                          check=True, env=os.environ).stdout.split()
    import_time, first_case = float(cold[0]), float(cold[1])
    run_case(args.ssp, cases[0], h)   # warm this process
    one_step = _minimum(lambda: run_case(args.ssp, cases[0], h), args.repeat)
    full = _minimum(lambda: run_case(args.ssp, cases[0], args.stop_time), args.repeat)
    stepping = (full - one_step) / (args.stop_time - h)   # wall s per simulated s

    print(f"{args.ssp}: {len(cases)} cases of {args.stop_time:g} s, step {h:.6g} s, {os.cpu_count()} cores")
    print(f"per worker, once: import {import_time:.2f} s, first one-step case {first_case:.2f} s "
          "(FMU extraction, first loads)")
    print(f"per case: start-up {one_step:.2f} s (instantiate, initialise, CSV, summary), stepping "
          f"{stepping:.2f} s per simulated s (RTF {stepping:.2f}); a {args.stop_time:g} s case {full:.2f} s, "
          f"start-up {100 * one_step / full:.0f} % of it")
    throughput, walls = {}, {}
    with tempfile.TemporaryDirectory() as folder:
        for workers in (int(w) for w in args.workers.split(",")):
            walls[workers] = _sweep(args.ssp, cases, args.stop_time, h, workers, folder)
            throughput[workers] = len(cases) / walls[workers]
            print(f"{workers} worker(s): {walls[workers]:.1f} s, {3600 * throughput[workers]:.0f} cases/h, "
                  f"{len(cases) * args.stop_time / walls[workers]:.3f} simulated s per wall s")
    base, most = min(throughput), max(throughput)
    efficiency = throughput[most] / (throughput[base] * most / base)
    if most != base:
        print(f"parallel efficiency {most} vs {base} worker(s): {100 * efficiency:.0f} % (target >= 90 %)")
    # a case in the sweep costs what it cost on one worker: its start-up there plus the stepping
    overhead = walls[base] * base / len(cases) - stepping * args.stop_time
    per_case = overhead + stepping * MAP_STOP_TIME
    rounds = math.ceil(MAP_CASES / MAP_WORKERS)
    once = import_time + first_case
    print(f"estimate, {MAP_CASES} cases of {MAP_STOP_TIME:g} s on {MAP_WORKERS} workers at this machine's per-core "
          f"speed: {per_case:.0f} s per case ({overhead:.1f} s of it start-up and sweep overhead), {rounds} rounds: "
          f"{(rounds * per_case + once) / 3600:.1f} h on dedicated cores, "
          f"{(rounds * per_case / efficiency + once) / 3600:.1f} h at the {100 * efficiency:.0f} % efficiency measured here")


if __name__ == "__main__":
    main()
