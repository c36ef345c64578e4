"""The procedural asset library, built at most once per machine: an on-disk cache plus in-process reuse.

:func:`cached_asset_database` returns :func:`teleop_sim.world.asset_library.build_asset_database`
``(seed, per_class)``, exactly (same records, same float64 vertices, same content hash), from:

1. this process's memory, when it has already made that library (workers reuse it across units);
2. else the on-disk cache entry ``CACHE_DIR/assets/<key>.npz``;
3. else a fresh build, written to the cache for the next process.

``CACHE_DIR`` is ``$TELEOP_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/teleop-inc3d``, else
``~/.cache/teleop-inc3d``. The key is ``assets-s<seed>-n<per_class>-c<code>-f<format>``: ``code``
is a digest of the source files that build the library (the mesh families, the library, the shape
features, the database), so a change to the generator never reads an old entry.

An entry is one ``.npz`` file (no pickles): ``index`` (the records and the library's content hash
as JSON, UTF-8 bytes) and ``v<i>`` / ``f<i>`` (float64 vertices, int64 faces of asset ``i``). It is
written to a temporary file in the same directory and renamed into place (``os.replace``), so
concurrent workers never see a partial entry and the last writer wins with identical bytes. On
reading, the zip CRCs and the recomputed content hash are checked; an entry that fails either is
reported (:class:`AssetCacheWarning`) and rebuilt. A cache directory that cannot be written costs
only the cache (the library is built and a warning says why).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import uuid
import warnings
from pathlib import Path

import numpy as np
import trimesh

from inc3d.assets import AssetDatabase, AssetRecord

#: Version of the cache entry layout.
CACHE_FORMAT = 1
CACHE_ENV = "TELEOP_CACHE_DIR"

_MEMORY: dict[str, AssetDatabase] = {}
_CODE_VERSION: str | None = None


class AssetCacheWarning(UserWarning):
    """A cache entry was unusable (and rebuilt), or the cache directory could not be written."""


def cache_dir() -> Path:
    """The cache root (see the module docstring); not created here."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "teleop-inc3d"


def code_version() -> str:
    """16 hex digits of SHA-256 over the source files that decide the library's content."""
    global _CODE_VERSION
    if _CODE_VERSION is None:
        import inc3d.assets
        import inc3d.shape_features
        import teleop_sim.world.asset_library
        import teleop_sim.world.meshes
        files = [Path(inc3d.assets.__file__), Path(inc3d.shape_features.__file__),
                 Path(teleop_sim.world.asset_library.__file__),
                 *sorted(Path(teleop_sim.world.meshes.__file__).parent.glob("*.py"))]
        h = hashlib.sha256()
        for f in files:
            h.update(f.name.encode() + b"\0" + f.read_bytes())
        _CODE_VERSION = h.hexdigest()[:16]
    return _CODE_VERSION


def cache_key(seed: int, per_class: int | None) -> str:
    """The entry name of library ``(seed, per_class)`` for this code."""
    return f"assets-s{int(seed)}-n{'all' if per_class is None else int(per_class)}-c{code_version()}-f{CACHE_FORMAT}"


def _write_entry(path: Path, db: AssetDatabase) -> None:
    index = {"format": CACHE_FORMAT, "content_hash": db.content_hash(), "library": db.library,
             "assets": [r.to_dict() for r in db.records]}
    arrays = {"index": np.frombuffer(json.dumps(index, sort_keys=True).encode("utf-8"), dtype=np.uint8)}
    for i, r in enumerate(db.records):
        m = db.mesh(r.asset_id)
        arrays[f"v{i}"] = np.asarray(m.vertices, dtype=np.float64)
        arrays[f"f{i}"] = np.asarray(m.faces, dtype=np.int64)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}")
    try:
        with open(tmp, "wb") as fh:
            fh.write(buf.getvalue())
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _read_entry(path: Path) -> AssetDatabase:
    """The database of a cache entry; raises ValueError when the entry is damaged."""
    with np.load(path, allow_pickle=False) as z:
        index = json.loads(bytes(z["index"]).decode("utf-8"))
        if index.get("format") != CACHE_FORMAT:
            raise ValueError(f"cache format {index.get('format')!r}, expected {CACHE_FORMAT}")
        records = [AssetRecord.from_dict(a) for a in index["assets"]]
        meshes = {r.asset_id: trimesh.Trimesh(z[f"v{i}"], z[f"f{i}"], process=False)
                  for i, r in enumerate(records)}
    db = AssetDatabase(records, meshes, library=index.get("library"))
    if db.content_hash() != index.get("content_hash"):
        raise ValueError(f"content hash {db.content_hash()} does not match the stored {index.get('content_hash')}")
    return db


def cached_asset_database(seed: int = 0, per_class: int | None = None,
                          root: str | os.PathLike | None = None) -> tuple[AssetDatabase, str]:
    """The procedural library ``build_asset_database(seed, per_class)``, built at most once per machine.

    Args:
        seed: library seed.
        per_class: assets per class; None: the library's default (``DEFAULT_PER_CLASS``).
        root: cache root (default :func:`cache_dir`).

    Returns:
        ``(database, source)`` with ``source`` one of ``"memory"``, ``"disk"``, ``"built"``
        (no entry yet) or ``"rebuilt"`` (the entry was damaged). Do not modify the database: it
        is shared by every caller in this process.
    """
    from teleop_sim.world.asset_library import DEFAULT_PER_CLASS, build_asset_database

    per_class = DEFAULT_PER_CLASS if per_class is None else per_class
    key = cache_key(seed, per_class)
    path = Path(root if root is not None else cache_dir()) / "assets" / f"{key}.npz"
    mem_key = f"{path.resolve()}"
    if mem_key in _MEMORY:
        return _MEMORY[mem_key], "memory"
    source = "built"
    db = None
    if path.is_file():
        try:
            db = _read_entry(path)
            source = "disk"
        except Exception as e:  # noqa: BLE001 - any damage (zip CRC, JSON, arrays, hash) means rebuild
            warnings.warn(AssetCacheWarning(f"asset cache entry {path} is damaged ({type(e).__name__}: {e}); "
                                            f"rebuilding it"), stacklevel=2)
            source = "rebuilt"
    if db is None:
        db = build_asset_database(seed=seed, per_class=per_class)
        try:
            _write_entry(path, db)
        except OSError as e:
            warnings.warn(AssetCacheWarning(f"cannot write the asset cache entry {path} ({e}); "
                                            f"the library is rebuilt in every process"), stacklevel=2)
    _MEMORY[mem_key] = db
    return db, source


def clear_memory() -> None:
    """Forget the libraries held in this process (tests)."""
    _MEMORY.clear()
