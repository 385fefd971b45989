"""Instructions per communication step of a whole system under the product's master, counted
with valgrind's callgrind (instructions, not seconds: the same count whatever else the machine
is doing).

Start-up (imports, extraction, instantiation, initialisation) is excluded by counting two runs of
different length and dividing the difference by the difference in steps. Both runs record at
100 Hz, as `benchmarks/system_rtf.py` does. Usage (after `dynplat build`):

    python benchmarks/step_instructions.py [ssp/fig16.ssp] [--short 0.2] [--long 1]
    python benchmarks/step_instructions.py ssp/fig16.ssp --package-root /path/to/other/checkout

`--package-root` counts another checkout's code (its dynplat_fmu and the archive given), to
compare two versions on the same machine. Needs valgrind (Debian package valgrind).
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

H = 1 / 1500

RUN = """
import sys
from pathlib import Path
from dynplat_fmu.master import simulate
simulate(sys.argv[1], Path(sys.argv[2]), stop_time=float(sys.argv[3]), progress=False, decimation=15)
"""


def instructions(ssp: Path, stop: float, package_root: Path | None, workdir: Path) -> int:
    """Total instructions (callgrind's Ir) of one run of `stop` seconds."""
    out = workdir / f"callgrind.{stop}.out"
    env = dict(os.environ, PYTHONHASHSEED="0")
    if package_root:
        env["PYTHONPATH"] = str(package_root)
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, "-c", RUN,
                    str(ssp), str(workdir / "r.csv"), repr(stop)],
                   env=env, cwd=workdir, check=True, capture_output=True, text=True)
    totals = re.search(r"^(?:summary|totals):\s*(\d+)", out.read_text(), re.M)
    return int(totals.group(1))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("ssp", nargs="?", default="ssp/fig16.ssp")
    # 1200 steps between the runs: a count that start-up variations (imports, first-call caches) barely move
    parser.add_argument("--short", type=float, default=0.2, help="simulated seconds of the short run (default 0.2)")
    parser.add_argument("--long", type=float, default=1.0, help="simulated seconds of the long run (default 1)")
    parser.add_argument("--package-root", type=Path, help="a checkout whose dynplat_fmu is counted instead")
    args = parser.parse_args()
    if not shutil.which("valgrind"):
        sys.exit("valgrind is not installed (apt-get install valgrind)")
    ssp = Path(args.ssp).resolve()
    with tempfile.TemporaryDirectory() as tmp:
        short = instructions(ssp, args.short, args.package_root, Path(tmp))
        long = instructions(ssp, args.long, args.package_root, Path(tmp))
    steps = round((args.long - args.short) / H)
    print(f"{ssp.name}: {(long - short) / steps / 1e3:.0f} k instructions per step "
          f"(callgrind, {args.short} s and {args.long} s runs, 100 Hz recording; start-up "
          f"{(short - round(args.short / H) * (long - short) / steps) / 1e9:.2f} G instructions)")


if __name__ == "__main__":
    main()
