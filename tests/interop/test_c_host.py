"""The Platform FMU in a host that is not Python: tests/c_host/host.c, a plain C program
that dlopens binaries/linux64/Platform.so and runs it (here 1 s at the static voltage,
recording x and F1; tests/interop/test_importers.py runs every FMU in it).

It runs with the environment `dynplat env` prints (dynplat_fmu.fmu.environment.python_environment()):
LD_PRELOAD of libpython (pythonfmu's binary does not link it), PYTHONHOME, PYTHONPATH.
Without LD_PRELOAD the guard library cannot load pythonfmu's binary (undefined symbol
_Py_NoneStruct): fmi2Instantiate logs that as fmi2Fatal and returns NULL.
"""
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import fmpy
import pytest
from fmpy import extract, read_model_description

from dynplat_fmu.fmu.environment import python_environment

from plant import static_force, static_voltage

HOST_SOURCE = Path(__file__).resolve().parents[1] / "c_host" / "host.c"
FMI2_HEADERS = Path(fmpy.__file__).parent / "c-code"   # the standard fmi2FunctionTypes.h, fmi2TypesPlatform.h
STATIC_VOLTAGE = static_voltage()   # V on both actuators: holds the platform at x = 0 (Table 1 defaults)
STEPS, H = 1500, 1.0 / 1500.0


def _compiler():
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return shutil.which(name)
    return None


def compile_host(out: Path) -> Path:
    """tests/c_host/host.c compiled to out (warnings are errors); pytest.skip without a compiler."""
    cc = _compiler()
    if cc is None:
        pytest.skip("no C compiler (cc/gcc/clang) on this machine")
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{FMI2_HEADERS}", "-o", str(out),
                    str(HOST_SOURCE), "-ldl"], check=True, capture_output=True, text=True)
    return out


@pytest.fixture(scope="module")
def host_binary(tmp_path_factory):
    return compile_host(tmp_path_factory.mktemp("c_host") / "host")


@pytest.fixture(scope="module")
def platform(built_fmus, tmp_path_factory):
    """(extracted directory, model description) of a freshly built Platform.fmu."""
    root = Path(extract(str(built_fmus["Platform"]), unzipdir=str(tmp_path_factory.mktemp("platform_c"))))
    return root, read_model_description(str(built_fmus["Platform"]))


def _run(host_binary, platform, env):
    root, md = platform
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [str(host_binary), str(root / "binaries" / "linux64" / "Platform.so"),
            (root / "resources").resolve().as_uri(), md.guid, str(STEPS), repr(H),
            *(f"{vr[n]}={STATIC_VOLTAGE!r}" for n in ("V1", "V2")), *(str(vr[n]) for n in ("x", "F1"))]
    return subprocess.run(args, env=env, capture_output=True, text=True, timeout=120)


def host_environment(**changes):
    """This process's environment with `dynplat env`'s variables, then changes (None removes)."""
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    env.update(python_environment())
    for name, value in changes.items():
        if value is None:
            env.pop(name, None)
        else:
            env[name] = value
    return env


def rows(stdout) -> list[list[float]]:
    """The host's "ROW t value..." lines as [t, value...]."""
    return [[float(v) for v in line.split()[1:]] for line in stdout.splitlines() if line.startswith("ROW ")]


def test_python_environment_points_at_this_python():
    env = python_environment()
    assert Path(env["LD_PRELOAD"]).is_file(), env["LD_PRELOAD"]
    assert Path(env["PYTHONHOME"], "lib", f"python{sys.version_info.major}.{sys.version_info.minor}", "os.py").is_file()
    # numpy and scipy must be importable by the embedded interpreter: either from PYTHONPATH
    # (the venv's site-packages when `dynplat env` runs inside a venv) or from PYTHONHOME's own.
    import numpy
    import scipy
    base_site = Path(sysconfig.get_paths(vars={"base": env["PYTHONHOME"], "platbase": env["PYTHONHOME"]})["platlib"])
    searched = [Path(p) for p in env["PYTHONPATH"].split(os.pathsep) if p] + [base_site]
    for module in (numpy, scipy):
        assert Path(module.__file__).parent.parent in searched, (module.__file__, searched)


def test_c_host_runs_the_platform_at_the_static_voltage(host_binary, platform):
    result = _run(host_binary, platform, host_environment())
    print(result.stdout, result.stderr)
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.rstrip().endswith("OK")
    table = rows(result.stdout)
    assert len(table) == STEPS and table[-1][0] == pytest.approx(STEPS * H, rel=1e-12)
    assert max(abs(x) for _, x, _ in table) < 1e-6
    assert table[-1][2] == pytest.approx(static_force(), rel=1e-3)


def test_c_host_without_ld_preload_cannot_instantiate(host_binary, platform):
    """pythonfmu's binary does not link libpython: dlopen of it fails on an undefined Python
    symbol, the guard reports that through the logger (fmi2Fatal) and fmi2Instantiate returns
    NULL. Nothing crashes; the host just cannot use the FMU."""
    result = _run(host_binary, platform, host_environment(LD_PRELOAD=None))
    print(result.stdout, result.stderr)
    assert result.returncode == 1
    assert "FAILED fmi2Instantiate returned NULL" in result.stdout
    log = [line for line in result.stdout.splitlines() if line.startswith("LOG ")]
    assert any("Fatal" in line and "undefined symbol" in line and "_Py" in line for line in log), log


def test_c_host_takes_numpy_from_pythonpath(host_binary, platform, tmp_path):
    """PYTHONPATH reaches the embedded interpreter and comes before PYTHONHOME's own
    site-packages (here PYTHONHOME's Python may have numpy too): a broken numpy first on
    PYTHONPATH makes the model's import, and so fmi2Instantiate, fail."""
    (tmp_path / "numpy").mkdir()
    (tmp_path / "numpy" / "__init__.py").write_text('raise ImportError("fake numpy on PYTHONPATH")\n')
    path = os.pathsep.join([str(tmp_path), python_environment()["PYTHONPATH"]])
    result = _run(host_binary, platform, host_environment(PYTHONPATH=path))
    assert result.returncode == 1
    assert "FAILED fmi2Instantiate returned NULL" in result.stdout
    assert "fake numpy on PYTHONPATH" in result.stdout
