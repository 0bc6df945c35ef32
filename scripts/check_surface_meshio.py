#!/usr/bin/env python3
"""Check the surface meshes `sph mesh` wrote with an independent reader (meshio).

Usage: python3 scripts/check_surface_meshio.py DIR_WITH_SURFACE_PVD [MESH.obj ...]

Parses DIR/surface.pvd, loads every .vtu it names (and any extra .obj/.ply files given) with
meshio and checks that each has finite points of shape (n, 3) and triangle cells whose indices
lie in range. Prints one OK line and exits 0, or prints what is wrong and exits 1.
Needs meshio (`pip install meshio`).
"""

import os
import sys
import xml.etree.ElementTree as ET


def fail(message):
    print(f"FAIL: {message}", file=sys.stderr)
    sys.exit(1)


def check(meshio, np, path):
    try:
        mesh = meshio.read(path)
    except (Exception, SystemExit) as e:  # noqa: BLE001
        fail(f"meshio could not read {path}: {type(e).__name__}: {e}")
    points = np.asarray(mesh.points)
    if points.ndim != 2 or points.shape[1] != 3 or not np.all(np.isfinite(points)):
        fail(f"{path}: points have shape {points.shape} or are not finite")
    triangles = [block.data for block in mesh.cells if block.type == "triangle"]
    if not triangles:
        fail(f"{path}: no triangle cells (has {[b.type for b in mesh.cells]})")
    cells = np.concatenate(triangles)
    if cells.min() < 0 or cells.max() >= len(points):
        fail(f"{path}: triangle indices outside the {len(points)} points")
    return len(cells)


def main():
    if len(sys.argv) < 2:
        fail(__doc__)
    import meshio
    import numpy as np

    directory = sys.argv[1]
    pvd = os.path.join(directory, "surface.pvd")
    files = [
        os.path.join(directory, d.get("file"))
        for d in ET.parse(pvd).getroot().iter("DataSet")
    ]
    if not files:
        fail(f"{pvd} lists no meshes")
    total = sum(check(meshio, np, f) for f in files + sys.argv[2:])
    print(f"OK: meshio read {len(files) + len(sys.argv) - 2} surface meshes, {total} triangles")


if __name__ == "__main__":
    main()
