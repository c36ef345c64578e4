"""Neural network parts of Incremental3D: triplet GCN, encoder with CLS, relation pooling, Box/Shape decoders."""

from inc3d.nn.decoders import BoxDecoder, ShapeDecoder
from inc3d.nn.encoder import GraphPart, LocalGraph, SceneGraphEncoder, build_local_graph
from inc3d.nn.features import BOX_CODE_DIM, NodeFeaturizer, NormStats, objects_to_arrays, wrap_tensor
from inc3d.nn.model import CONTEXTS, ModelConfig, SceneGraphNet
from inc3d.nn.relation_pool import POOL_DIM, RelationPool
from inc3d.nn.triplet_gcn import TripletGCNConv

__all__ = [
    "BOX_CODE_DIM", "BoxDecoder", "CONTEXTS", "GraphPart", "LocalGraph", "ModelConfig", "NodeFeaturizer",
    "NormStats", "POOL_DIM", "RelationPool", "SceneGraphEncoder", "SceneGraphNet", "ShapeDecoder",
    "TripletGCNConv", "build_local_graph", "objects_to_arrays", "wrap_tensor",
]
