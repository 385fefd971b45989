"""µs per communication step: the Platform's physics core alone, and every FMU through fmpy's
FMU2Slave (set all Real inputs, doStep, get all Real outputs) and through the product
master's call path (the same step as one dynplat_guard_step call with prebuilt ctypes
arguments, fmu/step_calls.py's StepCalls as the master uses them).

Usage: python benchmarks/fmu_step.py [--steps N]   (builds the FMUs into a temp folder)
"""
from __future__ import annotations

import argparse
import ctypes
import math
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description

from dynplat_fmu.fmi.registry import FMU_CLASSES
from dynplat_fmu.fmu import host
from dynplat_fmu.fmu.step_calls import StepCalls
from dynplat_fmu.fmu.package import build_all
from dynplat_fmu.core.parameters import PlatformParameters
from dynplat_fmu.core.platform import PlatformModel

H = 1 / 1500


def inputs(k):
    t = k * H
    return [0.9, 0.9, 0.01 * math.sin(6 * t), 0.06 * math.cos(6 * t), -0.36 * math.sin(6 * t),
            0.035 * math.sin(6 * t), 0.21 * math.cos(6 * t), -1.26 * math.sin(6 * t), 0.0, 0.0, 0.0, 0.0]


def per_step(run, steps):
    run(steps // 10)  # warm up
    t0 = time.perf_counter()
    run(steps)
    return (time.perf_counter() - t0) / steps * 1e6


def core(n_substeps, steps):
    model = PlatformModel(params=PlatformParameters(), n_substeps=n_substeps, max_substep=H / n_substeps)

    def run(n):
        for k in range(n):
            V1, V2, *base, m_L, d_L, F_L, T_L = inputs(k)
            model.step(H, V1, V2, base, m_L, d_L, F_L, T_L)
            model.signals(V1, V2, model.base_at_end(base, H), m_L, d_L, F_L, T_L)
    return per_step(run, steps)


def fmu(path: Path, steps: int, integers: dict | None = None):
    """µs per set-inputs / doStep / get-outputs cycle, all Real inputs and outputs."""
    md = read_model_description(str(path))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    slave = host.open_instance(extract(str(path)), md, "bench")   # fmpy's console logger
    slave.setupExperiment(startTime=0.0)
    for name, value in (integers or {}).items():
        slave.setInteger([vrs[name]], [value])
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    in_vrs = [v.valueReference for v in inputs]
    out_vrs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    starts = [float(v.start) for v in inputs]
    precomputed = [[s + 0.1 * (1 + abs(s)) * (1 + math.sin((i + 1) * 3 * k * H)) for i, s in enumerate(starts)]
                   for k in range(steps)]
    state = {"k": 0}

    def run(n):
        k0 = state["k"]
        for k in range(k0, k0 + n):
            if in_vrs:
                slave.setReal(in_vrs, precomputed[k % steps])
            slave.doStep(k * H, H)
            slave.getReal(out_vrs)
        state["k"] = k0 + n
    through_fmpy = per_step(run, steps)

    # The master's path: PyDLL view (GIL kept), prebuilt arguments, one fused call per step.
    c_time = ctypes.c_double()
    calls = StepCalls(slave, in_vrs, out_vrs, c_time, ctypes.c_double(H))
    fused, arguments, pack, in_values = calls.fused_step, calls.fused_args, calls.in_pack, calls.in_values
    n_in, out_view = calls.n_in, calls.out_view

    def run_master(n):
        k0 = state["k"]
        for k in range(k0, k0 + n):
            if n_in:
                pack(in_values, 0, *precomputed[k % steps])
            c_time.value = k * H
            if fused(*arguments) > 1:
                raise RuntimeError(f"dynplat_guard_step failed in call {calls.failed_call.value}")
            if out_view is not None:
                out_view.tolist()
        state["k"] = k0 + n
    through_master = per_step(run_master, steps)
    host.close(slave)
    return through_fmpy, through_master, len(in_vrs), len(out_vrs)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=15000)
    args = parser.parse_args()
    rows = [("Platform core step + signals, 1 RK4 substep", core(1, args.steps), None),
            ("Platform core step + signals, 2 RK4 substeps (default)", core(2, args.steps), None)]
    with tempfile.TemporaryDirectory() as tmp:
        fmus = {path.stem: path for path in build_all(Path(tmp))}
        cases = [(name, None) for name in FMU_CLASSES] + [("Platform", {"sensor_mode": 1})]
        for name, integers in cases:
            us, us_master, n_in, n_out = fmu(fmus[name], args.steps, integers)
            label = f"{name} FMU, set {n_in} / doStep / get {n_out}" + (" (rig sensors)" if integers else "")
            rows.append((label, us, us_master))
    width = max(len(name) for name, _, _ in rows)
    print(f"{'':<{width}}  {'FMU2Slave':>9}            {'master path':>11}")
    for name, us, us_master in rows:
        master = f"{us_master:7.1f} µs/step   RTF {us_master * 1e-6 * 1500:.3f}" if us_master is not None else ""
        print(f"{name:<{width}}  {us:7.1f} µs/step   RTF {us * 1e-6 * 1500:.3f}   {master}")

if __name__ == "__main__":
    main()
