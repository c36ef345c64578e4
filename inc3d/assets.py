"""Asset database: meshes, per-asset shape features, and retrieval by shape feature.

An asset's mesh is stored in its *unit-box frame*: its axis-aligned bounds are exactly
[-0.5, 0.5]^3, its front faces +x and its up is +z. Placing it in a scene scales it by the box
size, rotates it by the yaw and translates it to the box centre (:meth:`inc3d.graph.Box.transform`).
``extents`` keeps the asset's native size in metres (depth x, width y, height z) so that a box
from another source (SG-FRONT) can be matched to the asset that best fits it.

On disk a database is a directory::

    index.json          {"format": "inc3d-assets", "version": 1, "feature_dim": D, "assets": [...]}
    meshes/<id>.ply     one binary PLY per asset, unit-box frame

``index.json`` keeps extents and features exactly (float64 / float32 values written in full), so a
saved and reloaded database has the same records and the same :meth:`AssetDatabase.content_hash`;
PLY stores vertices as float32. An optional ``"library"`` entry names where the assets came from
(``{"seed": S, "per_class": N}`` for the procedural library; absent for the user's own meshes).

**Content hash** (:meth:`AssetDatabase.content_hash`, version :data:`CONTENT_HASH_VERSION`): the
SHA-256 (hex) of, for every asset in ascending ``asset_id`` order: the id and fine class (UTF-8,
length-prefixed), ``style_id`` and ``material_id`` (int64), ``extents`` (3 x float64), ``feature``
(D x float32), and the unit-box mesh at its stored precision: vertex and face counts (int64),
vertices as little-endian float32 (x, y, z per vertex) and faces as little-endian int32. Everything
that changes retrieval or a placed mesh changes the hash; a database and its saved copy hash alike.

The same code indexes real meshes (3D-FUTURE models): build records with
:func:`inc3d.shape_features.compute_shape_feature` on each mesh and save.
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np
import trimesh

from inc3d.graph import Box
from inc3d.vocab import FINE_TO_COARSE

FORMAT_NAME = "inc3d-assets"
FORMAT_VERSION = 1
#: Version of the content-hash definition (bump when what is hashed changes).
CONTENT_HASH_VERSION = 1


class AssetDatabaseError(ValueError):
    """A database directory that is missing, of another format, or inconsistent."""


@dataclass
class AssetRecord:
    """One asset.

    Attributes:
        asset_id: unique string id, e.g. ``"chair-003"``.
        cls: fine class name.
        style_id: integer style; assets sharing it are ``same style as``.
        material_id: integer material; assets sharing it are ``same material as``.
        extents: (3,) float, native size in metres (x depth, y width, z height).
        feature: (D,) float32 shape feature computed from the mesh geometry.
    """

    asset_id: str
    cls: str
    style_id: int
    material_id: int
    extents: np.ndarray
    feature: np.ndarray

    def __post_init__(self):
        self.extents = np.asarray(self.extents, dtype=np.float64).reshape(3)
        self.feature = np.asarray(self.feature, dtype=np.float32).reshape(-1)
        self.style_id = int(self.style_id)
        self.material_id = int(self.material_id)

    def to_dict(self) -> dict:
        return {
            "asset_id": self.asset_id,
            "cls": self.cls,
            "style_id": self.style_id,
            "material_id": self.material_id,
            "extents": [float(v) for v in self.extents],  # exact: repr of a float round-trips
            "feature": [float(v) for v in self.feature],  # exact float32 values
            "mesh": f"meshes/{self.asset_id}.ply",
        }

    @classmethod
    def from_dict(cls, d: dict) -> "AssetRecord":
        return cls(d["asset_id"], d["cls"], d["style_id"], d["material_id"], d["extents"], d["feature"])


def normalise_to_unit_box(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, np.ndarray]:
    """Scale and translate a mesh so its bounds are [-0.5, 0.5]^3.

    Returns:
        (normalised copy, (3,) native extents in the mesh's units).
    """
    lo, hi = mesh.bounds
    extents = np.maximum(hi - lo, 1e-9)
    out = mesh.copy()
    out.apply_translation(-(lo + hi) / 2)
    m = np.eye(4)
    m[:3, :3] = np.diag(1.0 / extents)
    out.apply_transform(m)
    return out, extents


class AssetDatabase:
    """Records plus their unit-box meshes, with retrieval by class and shape feature.

    Args:
        records: the assets; ids must be unique and features of one length.
        meshes: asset_id -> unit-box mesh; may be partial when loading lazily from ``root``.
        root: directory the database was loaded from (meshes are read on demand).
        library: where the assets came from, e.g. ``{"seed": 0, "per_class": 10}`` for the procedural
            library (``teleop_sim.world.asset_library``); None for the user's own meshes.
    """

    def __init__(self, records: Iterable[AssetRecord], meshes: dict[str, trimesh.Trimesh] | None = None,
                 root: str | os.PathLike | None = None, library: dict | None = None):
        self.records: list[AssetRecord] = list(records)
        ids = [r.asset_id for r in self.records]
        if len(set(ids)) != len(ids):
            raise AssetDatabaseError("asset ids must be unique")
        dims = {r.feature.shape[0] for r in self.records}
        if len(dims) > 1:
            raise AssetDatabaseError(f"all shape features must have one length, got lengths {sorted(dims)}")
        self.feature_dim: int = dims.pop() if dims else 0
        self._by_id = {r.asset_id: r for r in self.records}
        self._by_class: dict[str, list[AssetRecord]] = {}
        for r in self.records:
            self._by_class.setdefault(r.cls, []).append(r)
        self._class_features = {c: np.stack([r.feature for r in rs]) for c, rs in self._by_class.items()}
        self._meshes: dict[str, trimesh.Trimesh] = dict(meshes or {})
        self.root = Path(root) if root is not None else None
        self.library: dict | None = dict(library) if library is not None else None
        self._content_hash: str | None = None

    # -- lookup ---------------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.records)

    def __getitem__(self, asset_id: str) -> AssetRecord:
        try:
            return self._by_id[asset_id]
        except KeyError:
            raise KeyError(f"asset {asset_id!r} is not in the database ({len(self)} assets)") from None

    def __contains__(self, asset_id: str) -> bool:
        return asset_id in self._by_id

    @property
    def classes(self) -> list[str]:
        return sorted(self._by_class)

    def by_class(self, cls: str) -> list[AssetRecord]:
        """Assets of a fine class (empty list when none)."""
        return list(self._by_class.get(cls, []))

    def _candidates(self, cls: str) -> str | None:
        """The class whose assets stand in for ``cls``: itself, else a class of the same coarse class."""
        if cls in self._by_class:
            return cls
        coarse = FINE_TO_COARSE.get(cls)
        for other in sorted(self._by_class):
            if FINE_TO_COARSE.get(other) == coarse:
                return other
        return None

    # -- retrieval ------------------------------------------------------------------------------
    def retrieve(self, cls: str, feature: np.ndarray) -> AssetRecord | None:
        """Nearest asset (L2 on shape features) of class ``cls``.

        Falls back to a class with the same coarse class when ``cls`` has no asset; returns None
        when nothing fits.

        Args:
            cls: fine class name.
            feature: (D,) float shape feature.
        """
        stand_in = self._candidates(cls)
        if stand_in is None:
            return None
        feature = np.asarray(feature, dtype=np.float32).reshape(-1)
        if feature.shape[0] != self.feature_dim:
            raise ValueError(f"shape feature must have length {self.feature_dim}, got {feature.shape[0]}")
        d = np.sum((self._class_features[stand_in] - feature[None, :]) ** 2, axis=1)
        return self._by_class[stand_in][int(np.argmin(d))]

    def best_fit(self, cls: str, size: np.ndarray) -> AssetRecord | None:
        """Asset of class ``cls`` whose native extents best fit a box size (least log-ratio error).

        Used where a box carries no shape information (SG-FRONT import without meshes).

        Args:
            cls: fine class name.
            size: (3,) float box size in metres.
        """
        stand_in = self._candidates(cls)
        if stand_in is None:
            return None
        size = np.maximum(np.asarray(size, dtype=np.float64).reshape(3), 1e-6)
        recs = self._by_class[stand_in]
        ext = np.stack([r.extents for r in recs])
        err = np.sum(np.log(ext / size[None, :]) ** 2, axis=1)
        return recs[int(np.argmin(err))]

    # -- meshes ---------------------------------------------------------------------------------
    def mesh(self, asset_id: str) -> trimesh.Trimesh:
        """The asset's unit-box mesh (cached; do not modify in place)."""
        if asset_id not in self._meshes:
            rec = self[asset_id]
            if self.root is None:
                raise AssetDatabaseError(f"asset {rec.asset_id!r} has no mesh in memory and no root directory")
            path = self.root / "meshes" / f"{rec.asset_id}.ply"
            if not path.is_file():
                raise AssetDatabaseError(f"mesh file {path} for asset {rec.asset_id!r} is missing")
            self._meshes[asset_id] = trimesh.load(path, file_type="ply", force="mesh", process=False)
        return self._meshes[asset_id]

    def placed_mesh(self, asset_id: str, box: Box) -> trimesh.Trimesh:
        """A copy of the asset's mesh scaled, rotated and moved onto ``box`` (world frame, metres)."""
        m = self.mesh(asset_id).copy()
        m.apply_transform(box.transform())
        return m

    # -- identity -------------------------------------------------------------------------------
    def content_hash(self) -> str:
        """SHA-256 hex digest of the database's content (see the module docstring); computed once.

        Reads every mesh (from ``root`` when loaded lazily). The database must not be modified
        afterwards (the value is cached).
        """
        if self._content_hash is None:
            h = hashlib.sha256(f"inc3d-assets-content-v{CONTENT_HASH_VERSION}\n".encode())
            for r in sorted(self.records, key=lambda r: r.asset_id):
                for text in (r.asset_id, r.cls):
                    b = text.encode("utf-8")
                    h.update(struct.pack("<q", len(b)) + b)
                h.update(struct.pack("<qq", r.style_id, r.material_id))
                h.update(np.ascontiguousarray(r.extents, dtype="<f8").tobytes())
                h.update(struct.pack("<q", r.feature.shape[0]))
                h.update(np.ascontiguousarray(r.feature, dtype="<f4").tobytes())
                m = self.mesh(r.asset_id)
                v = np.ascontiguousarray(m.vertices, dtype="<f4")
                f = np.ascontiguousarray(m.faces, dtype="<i4")
                h.update(struct.pack("<qq", v.shape[0], f.shape[0]))
                h.update(v.tobytes())
                h.update(f.tobytes())
            self._content_hash = h.hexdigest()
        return self._content_hash

    def identity(self) -> dict:
        """What a session log records about its assets: ``{"content_hash", "count", "seed", "per_class"}``
        (``seed`` / ``per_class`` None unless this is the procedural library)."""
        lib = self.library or {}
        return {"content_hash": self.content_hash(), "count": len(self), "seed": lib.get("seed"),
                "per_class": lib.get("per_class")}

    # -- persistence ----------------------------------------------------------------------------
    def save(self, root: str | os.PathLike) -> Path:
        """Write ``index.json`` and ``meshes/*.ply`` under ``root``; deterministic bytes."""
        root = Path(root)
        (root / "meshes").mkdir(parents=True, exist_ok=True)
        for r in self.records:
            data = trimesh.exchange.ply.export_ply(self.mesh(r.asset_id), encoding="binary")
            (root / "meshes" / f"{r.asset_id}.ply").write_bytes(data)
        index = {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "feature_dim": self.feature_dim,
            "assets": [r.to_dict() for r in self.records],
        }
        if self.library is not None:
            index["library"] = self.library
        tmp = root / "index.json.tmp"
        tmp.write_text(json.dumps(index, indent=1, sort_keys=True))
        os.replace(tmp, root / "index.json")
        self.root = root
        return root

    @classmethod
    def load(cls, root: str | os.PathLike) -> "AssetDatabase":
        """Load a database directory written by :meth:`save` (meshes are read lazily)."""
        root = Path(root)
        path = root / "index.json"
        if not path.is_file():
            raise AssetDatabaseError(f"no asset database at {root}: expected {path}")
        index = json.loads(path.read_text())
        if index.get("format") != FORMAT_NAME:
            raise AssetDatabaseError(f"{path}: expected format {FORMAT_NAME!r}, got {index.get('format')!r}")
        if index.get("version") != FORMAT_VERSION:
            raise AssetDatabaseError(
                f"{path}: asset database version {index.get('version')} is not supported "
                f"(this build reads version {FORMAT_VERSION})")
        return cls([AssetRecord.from_dict(a) for a in index["assets"]], root=root, library=index.get("library"))
