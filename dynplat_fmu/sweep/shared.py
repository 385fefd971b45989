"""A sweep's SSP sent to each worker once: a worker plugin carries the archive's bytes to every
worker of the cluster, also to one that joins later or replaces a dead one (the scheduler keeps
the plugin), and unpacks it there into a folder that the worker's cases run from. Its tasks
then carry only the plugin's name, and no case writes or unpacks the archive again.

Imported by engine.run_sweep only: this module imports `distributed`, which a CLI command that
does not sweep should not pay for.
"""
from __future__ import annotations

import io
import shutil
import uuid
from pathlib import Path

from distributed.diagnostics.plugin import WorkerPlugin

from ..fmu import unzip
from .case import CASE_PREFIX, own_folder, remove_stale

PREFIX = "dynplat_sweep_ssp_"   # a worker's copy of the archive, <prefix><pid>_...


class SharedSSP(WorkerPlugin):
    """The archive unpacked on each worker into `folder`, removed at teardown.

    Parameters
    ----------
    data : bytes
        The SSP archive's bytes.
    """

    def __init__(self, data: bytes):
        self.data = data
        self.name = f"dynplat-ssp-{uuid.uuid4().hex[:12]}"   # one per sweep: sweeps sharing a cluster keep theirs
        self.folder: Path | None = None

    def setup(self, worker) -> None:
        """Unpack the archive into a folder of this worker's own, after removing what killed workers of
        this host left.

        Parameters
        ----------
        worker : distributed.Worker
            The worker the plugin is installed on (dask's WorkerPlugin protocol; not used).
        """
        for prefix in (PREFIX, CASE_PREFIX):   # what killed workers of this host left, at each sweep's start
            remove_stale(prefix)
        folder = own_folder(PREFIX)
        try:   # within the limits the worker's environment sets (fmu/unzip.py)
            unzip.extract(io.BytesIO(self.data), folder, "the sweep's SSP")
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise
        self.folder = folder

    def teardown(self, worker) -> None:
        """Remove the unpacked folder.

        Parameters
        ----------
        worker : distributed.Worker
            The worker the plugin is removed from (dask's WorkerPlugin protocol; not used).
        """
        if self.folder is not None:
            shutil.rmtree(self.folder, ignore_errors=True)
            self.folder = None
