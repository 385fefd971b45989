"""Packaging: FMU archives (pythonfmu slave + bundled core + guard library), enriched modelDescriptions."""
