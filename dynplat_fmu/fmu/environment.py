"""The environment a host without Python needs for the product's FMUs.

pythonfmu's Linux binary does not link libpython, so such a host preloads this Python's
library and points PYTHONHOME and PYTHONPATH at it (`dynplat env` prints them).
"""
from __future__ import annotations

import sys
import sysconfig
from pathlib import Path


def python_environment() -> dict[str, str]:
    """What a non-Python host needs to run pythonfmu FMUs with this Python."""
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    library = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or ""
    paths = sysconfig.get_paths()
    site = list(dict.fromkeys([paths["purelib"], paths["platlib"]]))  # differ on lib64 systems
    return {"LD_PRELOAD": str(libdir / library), "PYTHONHOME": sys.base_prefix, "PYTHONPATH": ":".join(site)}
