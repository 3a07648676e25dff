"""Robots as the policy sees them: action joints, kinematic graph (M_ij, SPD) and descriptors s_j."""

from morphformer.embodiment.core import (
    DESCRIPTOR_FEATURES,
    SPD_UNREACHABLE,
    ContactParams,
    Embodiment,
    EmbodimentBatch,
    Joint,
    standardise_descriptors,
)
from morphformer.embodiment.loader import BUILTIN_EMBODIMENTS, load_embodiment

__all__ = [
    "BUILTIN_EMBODIMENTS",
    "DESCRIPTOR_FEATURES",
    "SPD_UNREACHABLE",
    "ContactParams",
    "Embodiment",
    "EmbodimentBatch",
    "Joint",
    "load_embodiment",
    "standardise_descriptors",
]
