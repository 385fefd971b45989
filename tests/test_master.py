"""The master: time grid, algorithms and their delays, transformations, events, overrides, errors."""
import math
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest

from dynplat_fmu.master import SimulationError, UserInputError, simulate
from dynplat_fmu.metrics import load
from dynplat_fmu.scenarios import component
from dynplat_fmu.ssp.model import Connection, Event, LinearTransformation, System
from dynplat_fmu.ssp.writer import pack_ssp, without_unconnected_inputs

H = 1 / 1500
GAIN, OFFSET = 100.0, 0.5   # V per m of base heave, V


def loop_system(events=()):
    """BaseMotion -> ControlSum (C_C1 = GAIN y + OFFSET) -> Platform.V1, plus the base into the Platform."""
    components = [component("BaseMotion"), component("Platform"), component("ControlSum")]
    connections = [Connection("BaseMotion", s, "Platform", s) for s in ("y", "y_dot", "y_ddot", "phi", "phi_dot",
                                                                         "phi_ddot")]
    connections += [Connection("BaseMotion", "y", "ControlSum", "C_C1", LinearTransformation(GAIN, OFFSET)),
                    Connection("ControlSum", "V1", "Platform", "V1")]
    return without_unconnected_inputs(System("loop", "test loop", components, connections, 0.0, 0.2, H, list(events)))


@pytest.fixture(scope="module")
def loop_ssp(built_fmus, tmp_path_factory):
    return pack_ssp(loop_system(), built_fmus["Platform"].parent, tmp_path_factory.mktemp("ssp") / "loop.ssp")


def test_time_grid_is_exact(loop_ssp, tmp_path):
    result = load(simulate(loop_ssp, tmp_path / "r.csv", progress=False))
    k = np.arange(len(result["time"]))
    assert len(k) == 301
    np.testing.assert_array_equal(result["time"], k * H)  # t_k = t0 + k h, no summed drift


@pytest.mark.parametrize("algorithm, delay", [("gauss-seidel", 0), ("jacobi", 1)])
def test_algorithm_delays_and_linear_transformation(loop_ssp, tmp_path, algorithm, delay):
    """The voltage the Platform applies over [t_k, t_k+1) is GAIN y + OFFSET of the base at
    t_k under Gauss-Seidel and at t_k-1 under Jacobi (one connection, one step)."""
    result = load(simulate(loop_ssp, tmp_path / "r.csv", algorithm=algorithm, progress=False,
                           record=["BaseMotion.y", "Platform.V1_applied", "ControlSum.V1"]))
    t = result["time"]
    applied = result["Platform.V1_applied"][1:]           # row k+1 holds the voltage of step k
    base_at = 0.01 * np.sin(6 * (t[:-1] - delay * H))    # y(t_k - delay h)
    np.testing.assert_allclose(applied[delay + 1:], GAIN * base_at[delay + 1:] + OFFSET, rtol=0, atol=1e-12)


def test_initial_values_are_propagated(loop_ssp, tmp_path):
    result = load(simulate(loop_ssp, tmp_path / "r.csv", progress=False, stop_time=10 * H))
    assert result["ControlSum.V1"][0] == pytest.approx(OFFSET)  # from y(0) = 0 through the transformation
    assert result["BaseMotion.y_dot"][0] == pytest.approx(0.06)


def test_unpacked_folder_gives_the_same_result(loop_ssp, tmp_path):
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(loop_ssp) as z:
        z.extractall(folder)
    a = load(simulate(loop_ssp, tmp_path / "a.csv", progress=False))
    b = load(simulate(folder, tmp_path / "b.csv", progress=False))
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])


def test_override_changes_the_physics(loop_ssp, tmp_path):
    """With V1 = V2 = 0 and the base still, the sink speed is proportional to the mass."""
    def sink(mass):
        result = load(simulate(loop_ssp, tmp_path / f"{mass}.csv", progress=False, stop_time=0.1,
                               overrides={"Platform.M_P": mass, "ControlSum.enabled": "false",
                                          "BaseMotion.heave_amplitude": 0, "BaseMotion.pitch_amplitude": 0},
                               record=["Platform.x_dot"]))
        return result["Platform.x_dot"][-1]
    assert sink(18.2784) / sink(9.1392) == pytest.approx(2.0, rel=1e-3)


def test_decimation_and_chosen_columns(loop_ssp, tmp_path):
    path = simulate(loop_ssp, tmp_path / "r.csv", progress=False, decimation=30, record=["Platform.x"])
    header = path.read_text().splitlines()[0]
    assert header == '"time","Platform.x"'
    assert len(load(path)["time"]) == 11


@pytest.mark.parametrize("overrides, message", [({"Platform.M_Q": 1}, "M_Q"), ({"Nobody.x": 1}, "Nobody"),
                                                ({"Platform.M_P": "heavy"}, "M_P"),
                                                ({"Platform.x": 1.0}, "output")])
def test_bad_overrides_are_refused_before_running(loop_ssp, tmp_path, overrides, message):
    with pytest.raises(UserInputError, match=message):
        simulate(loop_ssp, tmp_path / "r.csv", overrides=overrides, progress=False)


def test_failure_names_instance_variable_and_time_and_keeps_rows(built_fmus, tmp_path):
    system = loop_system(events=[Event(0.1, "Platform.payload_mass", -1.0)])
    ssp = pack_ssp(system, built_fmus["Platform"].parent, tmp_path / "bad.ssp")
    with pytest.raises(SimulationError) as failure:
        simulate(ssp, tmp_path / "r.csv", progress=False)
    error = failure.value
    assert (error.instance, error.variable) == ("Platform", "payload_mass")
    assert error.time == pytest.approx(0.1, abs=H)
    assert "minimum" in str(error)
    assert error.partial == tmp_path / "r.partial.csv" and not (tmp_path / "r.csv").exists()
    kept = load(error.partial)["time"]
    assert kept[-1] == pytest.approx(0.1, abs=H) and len(kept) > 100


def test_event_applies_at_its_time(built_fmus, loop_ssp, tmp_path):
    system = loop_system(events=[Event(0.1, "Platform.F_L", 50.0)])
    ssp = pack_ssp(system, built_fmus["Platform"].parent, tmp_path / "event.ssp")
    with_event = load(simulate(ssp, tmp_path / "a.csv", progress=False, record=["Platform.x_ddot"]))
    without = load(simulate(loop_ssp, tmp_path / "b.csv", progress=False, record=["Platform.x_ddot"]))
    t = with_event["time"]
    changed = with_event["Platform.x_ddot"] != without["Platform.x_ddot"]
    assert not changed[t < 0.1 + H / 2].any()   # the step starting at 0.1 s is the first with the force
    assert changed[np.isclose(t, 0.1 + H, atol=1e-12)].all() and math.isfinite(with_event["Platform.x_ddot"][-1])


def test_fmpy_hosts_can_log_after_a_master_run(built_fmus, loop_ssp, tmp_path):
    """fmpy's logger proxy calls one Python logger for the whole process: after a master run it
    must be fmpy's console printer again, not the master's freed one (a segfault at the next
    message of an FMU instantiated with fmpy's default callbacks). Run in a subprocess so a
    crash fails this test only."""
    script = textwrap.dedent(f"""
        from fmpy import simulate_fmu
        from dynplat_fmu.master import simulate
        simulate({str(loop_ssp)!r}, {str(tmp_path / "r.csv")!r}, stop_time=0.01, progress=False)
        # A 1 s step lowers the estimator's 3 Hz pre-filter: a warning through the proxy.
        simulate_fmu({str(built_fmus["BaseEstimator"])!r}, stop_time=2.0, step_size=1.0, output_interval=1.0)
    """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    # fmpy's printer, "[WARNING] <message>" (the master's would add the instance name again)
    assert "[WARNING] BaseEstimator: BaseEstimator detection pre-filter cut-off 3 Hz lowered" in run.stdout
