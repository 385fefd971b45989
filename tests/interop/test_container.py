"""fmpy's container FMU of a scenario runs under fmpy and matches the product's master (Jacobi)."""
import math
import subprocess
import sys

import numpy as np
import pytest
from fmpy import simulate_fmu

from dynplat_fmu.export.container import build_container
from dynplat_fmu.core.parameters import PlatformParameters
from dynplat_fmu.master import simulate
from dynplat_fmu.metrics import load
from dynplat_fmu.scenarios import scenarios

H = 1 / 1500
COLUMNS = ["Platform.x", "Platform.theta", "ControlSum.V1"]


@pytest.fixture(scope="module")
def container(built_fmus, tmp_path_factory):
    return build_container(scenarios()["fig10"], built_fmus["Platform"].parent,
                           tmp_path_factory.mktemp("container") / "DynamicPlatformSystem.fmu")


def test_parameters_and_outputs_read_back(container):
    result = simulate_fmu(str(container), stop_time=0.02, step_size=H, output_interval=H,
                          output=["BaseMotion.y", "BaseMotion.y_dot", "Platform.stroke", "EquilibriumPoint.t_on"])
    t = result["time"]
    np.testing.assert_allclose(result["BaseMotion.y"], 0.01 * np.sin(6 * t), atol=1e-12)
    np.testing.assert_allclose(result["BaseMotion.y_dot"], 0.06 * np.cos(6 * t), atol=1e-12)
    assert (result["Platform.stroke"] == 0.25).all() and (result["EquilibriumPoint.t_on"] == 5.0).all()


def test_container_matches_the_master_in_jacobi_mode(container, scenario_archive, tmp_path):
    overrides = {"EquilibriumPoint.t_on": 1.0}
    got = simulate_fmu(str(container), stop_time=2.0, step_size=H, output_interval=H, output=COLUMNS,
                       start_values=overrides)
    ssp = scenario_archive("fig10")
    reference = load(simulate(ssp, tmp_path / "r.csv", stop_time=2.0, algorithm="jacobi", progress=False,
                              record=COLUMNS, overrides=overrides))
    # The container starts its connections at 0: over the first step the Platform misses the
    # base's initial velocity, a constant offset of y_dot(0) h in heave and (a/R) phi_dot(0) h in pitch.
    p = PlatformParameters()
    heave_offset, pitch_offset = 0.06 * H, p.a / p.R * math.radians(2) * 6 * H
    n = min(len(got), len(reference["time"]))
    assert np.abs(got["Platform.x"][:n] - reference["Platform.x"][:n]).max() < 1.1 * heave_offset
    assert np.abs(got["Platform.theta"][:n] - reference["Platform.theta"][:n]).max() < 1.1 * pitch_offset
    assert np.abs(got["ControlSum.V1"][:n] - reference["ControlSum.V1"][:n]).max() < 1e-3
    assert np.ptp(got["ControlSum.V1"]) > 0.5  # the loop is closed: the Equilibrium Point acts


def test_fmpy_command_line_runs_the_container(container, tmp_path):
    out = tmp_path / "container.csv"
    run = subprocess.run([sys.executable, "-m", "fmpy", "simulate", str(container), "--stop-time", "0.1",
                          "--output-interval", repr(H), "--output-file", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-400:]
    assert '"Platform.x"' in out.read_text().splitlines()[0]
