"""dynplat-fmu: the dynamic platform of Rieger & Bouazza-Marouf as FMI 2.0 co-simulation FMUs.

Layers, lowest first; a module imports only from its own layer or one below
(tests/test_layers.py):
  core/        physics and control in plain Python (numpy/scipy only, no FMI)
  fmi/         pythonfmu slave classes over the core, their ports, the model registry
  fmu/         FMU packaging, the modelDescription, the C guard, the FMU host
  ssp/         SSP 1.0 data model, writer and reader
  scenarios    the product's systems (paper figures, sea)
  master/      the co-simulation master
  metrics, plots, summary   figures, pictures and the run summary of a result
  export/, compliance/, sweep/   OSP files, container FMU, cross-check, README tables;
               compliance checks; parameter sweeps on Dask and operability maps
  cli          the `dynplat` command
"""
__version__ = "0.1.0"
