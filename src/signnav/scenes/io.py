"""Saving and loading scenes: a ``.glb`` mesh beside a ``.json`` file with the semantics.

``save_scene`` writes ``{scene_id}.glb`` and ``{scene_id}.json`` into a folder, each atomically (a temporary
file in the same folder, then ``os.replace``), so a reader never sees half a file.

The JSON file is ``{"format": "signnav-scene", "version": 1, "mesh": {...}, **scene.to_dict()}`` with sorted
keys and compact separators, so the same scene always gives the same bytes.

Axes of the ``.glb``: glTF is y-up, our world is z-up (:mod:`signnav.geometry`). The mesh is written in glTF's
convention, world point (x, y, z) stored as (x, z, -y) (``WORLD_TO_GLTF``), so that Blender, three.js viewers
and Habitat show the building upright; Blender's importer turns it back into (x, y, z).
:func:`load_scene_mesh` undoes the rotation, so what it returns is in the world frame again. The JSON's
``mesh`` entry records this.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import trimesh

from signnav.errors import SignnavError
from signnav.fileio import atomic_write_bytes, read_json
from signnav.scenes.mesh import build_scene_mesh
from signnav.scenes.semantics import Scene

SCENE_FORMAT = "signnav-scene"
SCENE_FORMAT_VERSION = 1
WORLD_TO_GLTF = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
"""Homogeneous transform from the world frame (z up) to glTF's (y up): (x, y, z) -> (x, z, -y)."""


def save_scene(scene: Scene, directory: str | os.PathLike[str], labels: bool = False) -> tuple[Path, Path]:
    """Write ``{scene_id}.glb`` and ``{scene_id}.json`` into ``directory`` (created if missing).

    Args:
        scene: the scene to save.
        directory: destination folder.
        labels: draw place names beside the arrows on the mesh's signs.

    Returns:
        (glb path, json path).
    """
    scene_id = scene.scene_id
    if not scene_id or scene_id in (".", "..") or any(c in scene_id for c in "/\\\0"):
        raise SignnavError(f"scene id {scene_id!r} cannot be a file name; rename the floor plan")
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise SignnavError(f"{directory}: cannot create the scene folder ({error.strerror})") from error
    glb_path, json_path = directory / f"{scene_id}.glb", directory / f"{scene_id}.json"
    document = {
        "format": SCENE_FORMAT,
        "version": SCENE_FORMAT_VERSION,
        "mesh": {
            "file": glb_path.name,
            "axes": "gltf y-up: world (x, y, z) stored as (x, z, -y)",
            "labels": labels,
        },
        **scene.to_dict(),
    }
    text = json.dumps(document, sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=False)
    atomic_write_bytes(glb_path, scene_glb_bytes(build_scene_mesh(scene, labels=labels)))
    atomic_write_bytes(json_path, text.encode("utf-8"))
    return glb_path, json_path


def scene_glb_bytes(mesh: trimesh.Scene) -> bytes:
    """A world-frame (z-up) mesh as GLB bytes in glTF's y-up axes (see the module docstring)."""
    export = trimesh.Scene()
    export.metadata["signnav"] = {"world_up": "z", "world_to_gltf": "(x, y, z) -> (x, z, -y)"}
    for node in mesh.graph.nodes_geometry:
        transform, geometry_name = mesh.graph[node]
        geometry = mesh.geometry[geometry_name]
        moved = geometry.copy()
        moved.apply_transform(WORLD_TO_GLTF @ transform)
        export.add_geometry(moved, geom_name=geometry_name, node_name=node)
    return export.export(file_type="glb", include_normals=True)


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read a scene from its ``.json`` (or from its ``.glb``, by finding the ``.json`` beside it).

    Raises:
        SignnavError: the file is missing, not JSON, not a signnav scene, from a newer signnav, or malformed.
    """
    path = Path(path)
    if path.suffix.lower() == ".glb":
        path = path.with_suffix(".json")
    data = read_json(path, "scene file")
    if not isinstance(data, dict) or data.get("format") != SCENE_FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise SignnavError(f"{path}: not a signnav scene file (format {found!r}, expected {SCENE_FORMAT!r})")
    version = data.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise SignnavError(f"{path}: bad scene format version {version!r}")
    if version > SCENE_FORMAT_VERSION:
        raise SignnavError(
            f"{path}: scene format version {version} is newer than this signnav reads "
            f"(up to {SCENE_FORMAT_VERSION}); upgrade signnav"
        )
    try:
        return Scene.from_dict(data)
    except Exception as error:  # any failure to parse untrusted content is a malformed file
        raise SignnavError(f"{path}: malformed scene file ({_one_line(error)})") from error


def load_scene_mesh(path: str | os.PathLike[str]) -> trimesh.Trimesh:
    """All triangles of a saved scene's ``.glb`` (or of the ``.glb`` beside a ``.json``), in the world frame.

    Returns:
        one Trimesh, z up, vertices not merged; ``metadata["parts"]`` maps each part (the GLB's node
        names: "walls", "floor", ... as in ``MESH_PARTS``) to its [first, last + 1) face range.

    Raises:
        SignnavError: the file is missing, not a GLB, or holds no triangles.
    """
    path = Path(path)
    if path.suffix.lower() == ".json":
        path = path.with_suffix(".glb")
    if not path.is_file():
        raise SignnavError(f"{path}: no such scene mesh file")
    try:
        loaded = trimesh.load_scene(path, file_type="glb", process=False)
    except Exception as error:  # trimesh raises many kinds on a damaged file
        raise SignnavError(f"{path}: not a readable GLB mesh ({_one_line(error)})") from error
    gltf_to_world = np.linalg.inv(WORLD_TO_GLTF)
    order = list(loaded.geometry)
    nodes = sorted(
        loaded.graph.nodes_geometry, key=lambda node: (order.index(loaded.graph[node][1]), str(node))
    )
    vertices, faces, parts, vertex_count, face_count = [], [], {}, 0, 0
    for node in nodes:
        transform, geometry_name = loaded.graph[node]
        geometry = loaded.geometry[geometry_name]
        if not isinstance(geometry, trimesh.Trimesh) or len(geometry.faces) == 0:
            continue
        vertices.append(trimesh.transform_points(geometry.vertices, gltf_to_world @ transform))
        faces.append(geometry.faces + vertex_count)
        parts[str(node)] = [face_count, face_count + len(geometry.faces)]
        vertex_count += len(geometry.vertices)
        face_count += len(geometry.faces)
    if not faces:
        raise SignnavError(f"{path}: the GLB mesh holds no triangles")
    mesh = trimesh.Trimesh(vertices=np.concatenate(vertices), faces=np.concatenate(faces), process=False)
    mesh.metadata["parts"] = parts
    return mesh


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text}" if text else type(error).__name__
