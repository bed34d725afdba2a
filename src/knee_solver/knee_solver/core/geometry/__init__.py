"""Mesh generation for bundled specimens and exact mesh point queries.

Submodules: ``mesh_queries`` (signed distance, winding number),
``primitives`` (watertight solids built from grids), ``stl`` (deterministic
binary STL), ``dimensions`` (the stated anatomical dimensions) and
``knee`` (implant, bone and cartilage meshes from those dimensions).
"""
