"""Generators: Incremental3D, its ablation, Baseline 1, Baseline 2 and passthrough (one interface)."""

from inc3d.methods.base import (METHODS, Generator, MethodSpec, checkpoint_path, make_method, method_spec,
                                register_method)
from inc3d.methods.incremental3d import IncrementalGenerator, load_generator, place
from inc3d.methods.baseline1 import FullRegenerationGenerator
from inc3d.methods import baseline2 as _baseline2  # noqa: F401  (registers baseline2)
from inc3d.methods.passthrough import PassthroughGenerator

__all__ = [
    "METHODS", "FullRegenerationGenerator", "Generator", "IncrementalGenerator", "MethodSpec",
    "PassthroughGenerator", "checkpoint_path", "load_generator", "make_method", "method_spec", "place",
    "register_method",
]
