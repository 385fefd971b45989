"""`python -m dynplat_fmu.compliance --child ...`: the child process of isolation.fmu_checks."""
import sys

from .isolation import child

if sys.argv[1:2] == ["--child"]:
    child(sys.argv[2:])
