"""The checks of an SSP archive: "SSP 1.0 schemas" and "read_ssp" (loads, with all its FMUs)."""
from __future__ import annotations

from pathlib import Path

from ..ssp.reader import read_ssp, validate_ssp
from .result import CheckResult, run_check


def schema(path: Path) -> tuple[list[str], str]:
    """The archive's problems against the SSP 1.0 schemas."""
    problems = validate_ssp(path)
    return problems, f"({len(problems)} problems)" + (": " + "; ".join(problems[:5]) if problems else "")


def load(path: Path) -> tuple[list[str], str]:
    """read_ssp loads the archive and finds an FMU for every component."""
    with read_ssp(path) as loaded:
        comps = loaded.system.components
        missing = [c.name for c in comps if not loaded.fmu_path(c).is_file()]
        if missing:
            problem = f"FMUs missing for {', '.join(missing)}"
            return [problem], problem
        return [], f"{len(comps)} components, all FMUs present"


def ssp_checks(path: Path) -> list[CheckResult]:
    """Both checks of the SSP archive (or folder) at `path`."""
    return [run_check(path.name, "SSP 1.0 schemas", lambda: schema(path)),
            run_check(path.name, "read_ssp", lambda: load(path))]
