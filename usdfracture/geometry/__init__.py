"""The geometry core: solids, Delaunay tetrahedra, Voronoi cells and their clipping to meshes, polygons in
CSR form, exact mass properties, rotations, site distributions, rough cut faces and convex decomposition.

Nothing here reads or writes USD: every function takes and returns numpy arrays (or the ``Fracture`` that
holds them, ``shards``)."""
