"""A small SSP system and archive edits shared by the master's and the command line's tests."""
import shutil
import zipfile
from pathlib import Path

from dynplat_fmu.scenarios import component
from dynplat_fmu.ssp.model import Connection, LinearTransformation, System
from dynplat_fmu.ssp.writer import without_unconnected_inputs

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


def rewritten(archive: Path, target: Path, member: str, edit) -> Path:
    """A copy of `archive` with `member` replaced by edit(its bytes)."""
    with zipfile.ZipFile(archive) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.namelist():
            data = src.read(item)
            dst.writestr(item, edit(data) if item == member else data)
    return target


def copy_fmus(built_fmus: dict, folder: Path) -> Path:
    """folder/fmus holding a copy of every built FMU (beside a test's own archives and vendor FMUs)."""
    fmus = folder / "fmus"
    fmus.mkdir()
    for path in built_fmus.values():
        shutil.copy(path, fmus)
    return fmus
