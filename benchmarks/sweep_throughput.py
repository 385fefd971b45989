"""Throughput of `dynplat sweep`: the same sweep (default 16 cases of the operability preset:
Hs x Tp x seed = 2 x 2 x 4) on the embedded LocalCluster with 1 and with 2 workers, the
per-case start-up cost against the stepping time, where the CPU goes, and from these an
estimate for a 1000-case operability map on 64 workers.

Throughput is cases per hour and simulated seconds per wall second over the sweep, its workers
warmed first (each has imported the package and run one case of one step), so the figure is
the steady rate of a long sweep; parallel efficiency = throughput(2) / (2 throughput(1)).
Start-up per case: `import` in a fresh interpreter (once per worker), the first one-step case in
that interpreter (FMU extraction, first loads: once per worker), and a one-step case in a warm
process, on fresh instances and on the instances the case before left (fmi2Reset, what a sweep's
worker does); stepping = the difference of a --stop-time case and a one-step case, per
simulated second. Other processes on the machine slow single runs, so each in-process timing is
the minimum of --repeat runs, and CPU seconds are given beside wall seconds.

Where the loss is: for each sweep, the CPU seconds of the workers (per case) and of this
process (the client, and on the embedded cluster the scheduler and the nannies too), the
machine's CPU used by other processes and stolen by the hypervisor, and the load average. The
machine's own ceiling: the same cases in 1 and in 2 plain processes without Dask (--no-ceiling
skips it). Usage: python benchmarks/sweep_throughput.py [ssp/sea.ssp] [--cases 16]
[--stop-time 1] [--workers 1,2] [--repeat 2] [--no-ceiling] (run `dynplat build` first).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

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
# One plain process of the ceiling: warm, then run its share of the cases; prints its wall and CPU s.
PLAIN = """import json, sys, time
from dynplat_fmu.sweep.engine import run_case
ssp, stop, cases = sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3])
run_case(ssp, cases[0], float(sys.argv[4]))
t0, c0 = time.perf_counter(), time.process_time()
assert all(run_case(ssp, case, stop)["status"] == "ok" for case in cases)
print(time.perf_counter() - t0, time.process_time() - c0)
"""


def _minimum(run, repeat):
    """(minimum wall s, minimum CPU s of this process) over `repeat` runs."""
    walls, cpus = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        row = run()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        assert row["status"] == "ok", row["error"]
    return min(walls), min(cpus)


def _cpu(process: psutil.Process) -> float:
    times = process.cpu_times()
    return times.user + times.system


class _MachineCpu:
    """CPU seconds of the whole machine between start and stop: busy (user, system, ...) and stolen."""

    def __init__(self):
        self.before = psutil.cpu_times()

    def stop(self):
        after = psutil.cpu_times()
        delta = {f: getattr(after, f) - getattr(self.before, f) for f in after._fields}
        busy = sum(v for f, v in delta.items() if f not in ("idle", "iowait", "steal", "guest", "guest_nice"))
        return busy, delta.get("steal", 0.0)


def _sweep(ssp, cases, stop, h, workers, folder):
    """One warmed sweep: its wall time and where the CPU went."""
    with cluster(workers) as client:
        # warm every worker (the package imported, the FMUs extracted), as in a long sweep
        client.gather([client.submit(run_case, Path(ssp).read_bytes(), {}, h, workers=[w], pure=False)
                       for w in client.nthreads()])
        pids = list(client.run(os.getpid).values())
        here, others = psutil.Process(), [psutil.Process(p) for p in pids]
        table = ResultTable(Path(folder) / f"w{workers}.parquet")
        load = os.getloadavg()[0]
        machine = _MachineCpu()
        c_here, c_workers = _cpu(here), [_cpu(p) for p in others]
        t0 = time.perf_counter()
        report = run_sweep(client, ssp, cases, table, stop_time=stop, progress=False)
        wall = time.perf_counter() - t0
        c_here = _cpu(here) - c_here
        c_workers = sum(_cpu(p) - c for p, c in zip(others, c_workers))
        busy, steal = machine.stop()
    assert report.failed == 0, table.frame()["error"].tolist()
    return {"wall": wall, "client": c_here, "workers": c_workers, "others": max(0.0, busy - c_here - c_workers),
            "steal": steal, "load": (load, os.getloadavg()[0])}


def _ceiling(ssp, cases, stop, h, processes):
    """(wall s, CPU s) of the cases split over `processes` plain processes started together."""
    shares = [cases[i::processes] for i in range(processes)]
    running = [subprocess.Popen([sys.executable, "-c", PLAIN, ssp, repr(stop), json.dumps(share), repr(h)],
                                stdout=subprocess.PIPE, text=True, env=os.environ) for share in shares]
    walls, cpus = zip(*(map(float, p.communicate()[0].split()) for p in running))
    return max(walls), sum(cpus)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("ssp", nargs="?", default="ssp/sea.ssp")
    parser.add_argument("--cases", type=int, default=16)
    parser.add_argument("--stop-time", type=float, default=1.0, help="s simulated per case")
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--no-ceiling", action="store_true", help="skip the plain-process ceiling")
    args = parser.parse_args()
    with read_ssp(args.ssp, require_fmus=False) as loaded:
        h = loaded.system.step_size
    seeds = max(1, math.ceil(args.cases / 4))
    cases = preset_cases([2.0, 3.0], [7.0, 9.0], list(range(1, seeds + 1)))[:args.cases]
    print(f"load average at the start {' '.join(f'{v:.2f}' for v in os.getloadavg())}")

    cold = subprocess.run([sys.executable, "-c", COLD, args.ssp, repr(h)], capture_output=True, text=True,
                          check=True, env=os.environ).stdout.split()
    import_time, first_case = float(cold[0]), float(cold[1])
    run_case(args.ssp, cases[1], h)   # warm this process; its instances are kept for the next case
    fresh, fresh_cpu = _minimum(lambda: run_case(args.ssp, cases[0], h, reuse_instances=False), args.repeat)
    reused, reused_cpu = _minimum(lambda: run_case(args.ssp, cases[0], h), args.repeat)
    full, _ = _minimum(lambda: run_case(args.ssp, cases[0], args.stop_time), args.repeat)
    stepping = (full - reused) / (args.stop_time - h)   # wall s per simulated s

    print(f"{args.ssp}: {len(cases)} cases of {args.stop_time:g} s, step {h:.6g} s, {os.cpu_count()} cores")
    print(f"per worker, once: import {import_time:.2f} s, first one-step case {first_case:.2f} s "
          "(FMU extraction, first loads)")
    print(f"per case: start-up on fresh instances {fresh:.3f} s ({fresh_cpu:.3f} s CPU), on reused instances "
          f"{reused:.3f} s ({reused_cpu:.3f} s CPU; reuse saves {fresh - reused:.3f} s, target <= 0.4 s); "
          f"stepping {stepping:.2f} s per simulated s (RTF {stepping:.2f}); a {args.stop_time:g} s case "
          f"{full:.2f} s, start-up {100 * reused / full:.0f} % of it")
    throughput, walls = {}, {}
    with tempfile.TemporaryDirectory() as folder:
        for workers in (int(w) for w in args.workers.split(",")):
            m = _sweep(args.ssp, cases, args.stop_time, h, workers, folder)
            walls[workers] = m["wall"]
            throughput[workers] = len(cases) / walls[workers]
            print(f"{workers} worker(s): {walls[workers]:.1f} s, {3600 * throughput[workers]:.0f} cases/h, "
                  f"{len(cases) * args.stop_time / walls[workers]:.3f} simulated s per wall s; CPU s: workers "
                  f"{m['workers']:.1f} ({m['workers'] / len(cases):.2f} per case), client+scheduler+nannies "
                  f"{m['client']:.1f}, other processes {m['others']:.1f}, stolen {m['steal']:.1f}; "
                  f"load {m['load'][0]:.2f} -> {m['load'][1]:.2f}")
    base, most = min(throughput), max(throughput)
    efficiency = throughput[most] / (throughput[base] * most / base)
    if most != base:
        print(f"parallel efficiency {most} vs {base} worker(s): {100 * efficiency:.0f} % (target >= 90 %)")
        if not args.no_ceiling:
            (one, one_cpu), (many, many_cpu) = (_ceiling(args.ssp, cases, args.stop_time, h, n) for n in (base, most))
            print(f"ceiling, plain processes without Dask: {base}: {one:.1f} s ({one_cpu / len(cases):.2f} CPU s "
                  f"per case), {most}: {many:.1f} s ({many_cpu / len(cases):.2f} CPU s per case), efficiency "
                  f"{100 * one * base / (many * most):.0f} %")
    # a case in the sweep costs what it cost on one worker: its start-up there plus the stepping
    overhead = walls[base] * base / len(cases) - stepping * args.stop_time
    per_case = overhead + stepping * MAP_STOP_TIME
    rounds = math.ceil(MAP_CASES / MAP_WORKERS)
    once = import_time + first_case
    print(f"estimate, {MAP_CASES} cases of {MAP_STOP_TIME:g} s on {MAP_WORKERS} workers at this machine's per-core "
          f"speed: {per_case:.0f} s per case ({overhead:.1f} s of it start-up and sweep overhead), {rounds} rounds: "
          f"{(rounds * per_case + once) / 3600:.1f} h on dedicated cores, "
          f"{(rounds * per_case / efficiency + once) / 3600:.1f} h at the {100 * efficiency:.0f} % efficiency measured here")
    print(f"load average at the end {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
