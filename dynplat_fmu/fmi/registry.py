"""The product's FMUs: model name -> slave class.

The one list of models every layer above takes its FMUs from (packaging, scenarios, exports).
"""
from __future__ import annotations

import importlib

# Model name -> slave class (module in this package, class name).
FMU_CLASSES = {
    "BaseMotion": ("base_motion", "BaseMotionSlave"),
    "VesselAdapter": ("base_motion", "VesselAdapterSlave"),
    "Platform": ("platform", "PlatformSlave"),
    "BaseEstimator": ("controllers", "BaseEstimatorSlave"),
    "Feedforward": ("controllers", "FeedforwardSlave"),
    "EquilibriumPoint": ("controllers", "EquilibriumPointSlave"),
    "DriftCompensation": ("controllers", "DriftCompensationSlave"),
    "SystemIdentification": ("controllers", "SystemIdentificationSlave"),
    "ControlSum": ("controllers", "ControlSumSlave"),
}


def slave_class(model_name: str):
    """The pythonfmu slave class of FMU `model_name` (a key of FMU_CLASSES)."""
    module, cls = FMU_CLASSES[model_name]
    return getattr(importlib.import_module(f".{module}", __package__), cls)
