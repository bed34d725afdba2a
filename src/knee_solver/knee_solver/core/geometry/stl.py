"""Deterministic binary STL writing.

Data form: ``vertices`` (n_vertices, 3) float64 m, ``faces`` (n_faces, 3)
int64, counter-clockwise seen from outside. The file holds a fixed 80-byte
header, the face count, and per face the float32 unit normal, three float32
vertices and a zero attribute word, so equal inputs give equal bytes.
"""

from __future__ import annotations

import pathlib

import numpy as np

HEADER = b"kneesim binary STL, metres".ljust(80, b" ")


def stl_bytes(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    """Binary STL content of a triangle mesh.

    Parameters
    ----------
    vertices : (n_vertices, 3) float64, m
    faces : (n_faces, 3) int64

    Returns
    -------
    bytes
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    tri = vertices[faces]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    record = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)),
                       ("attribute", "<u2")])
    data = np.zeros(len(faces), dtype=record)
    data["normal"] = normals
    data["vertices"] = tri
    return HEADER + np.uint32(len(faces)).astype("<u4").tobytes() + data.tobytes()


def write_stl(path: str | pathlib.Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Write a binary STL file (see :func:`stl_bytes`)."""
    pathlib.Path(path).write_bytes(stl_bytes(vertices, faces))
