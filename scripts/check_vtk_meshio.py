#!/usr/bin/env python3
"""Check a VTK particle series written by sph-io with an independent reader (meshio).

Usage: python3 scripts/check_vtk_meshio.py DIR_WITH_SERIES_PVD

Parses DIR/series.pvd, loads every .vtu it names with meshio and checks that each has points of
shape (n, 3), point data `velocity` (n, 3), `density` (n,) and `pressure` (n,), all finite.
Prints one OK line and exits 0, or prints what is wrong and exits 1.
Needs meshio (`pip install meshio`).
"""

import os
import sys
import xml.etree.ElementTree as ET


def fail(message):
    print(f"FAIL: {message}", file=sys.stderr)
    sys.exit(1)


def check_frame(meshio, np, path):
    try:
        mesh = meshio.read(path)
    # meshio raises SystemExit (not an exception of its own) on some unreadable files.
    except (Exception, SystemExit) as e:  # noqa: BLE001
        fail(f"meshio could not read {path}: {type(e).__name__}: {e}")

    points = np.asarray(mesh.points)
    if points.ndim != 2 or points.shape[1] != 3:
        fail(f"{path}: points have shape {points.shape}, expected (n, 3)")
    n = points.shape[0]
    if not np.all(np.isfinite(points)):
        fail(f"{path}: points contain non-finite values")

    expected = {"velocity": (n, 3), "density": (n,), "pressure": (n,)}
    for name, shape in expected.items():
        if name not in mesh.point_data:
            fail(f"{path}: point data `{name}` is missing (has {sorted(mesh.point_data)})")
        values = np.asarray(mesh.point_data[name])
        if values.shape != shape:
            fail(f"{path}: point data `{name}` has shape {values.shape}, expected {shape}")
        if not np.all(np.isfinite(values)):
            fail(f"{path}: point data `{name}` contains non-finite values")

    vertices = sum(len(block.data) for block in mesh.cells if block.type == "vertex")
    if vertices != n:
        fail(f"{path}: {vertices} vertex cells for {n} points")
    return n


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    directory = argv[1]
    pvd = os.path.join(directory, "series.pvd")

    try:
        import meshio
        import numpy as np
    except ImportError as e:
        fail(f"cannot import meshio/numpy ({e}); install with `pip install meshio`")

    try:
        root = ET.parse(pvd).getroot()
    except (OSError, ET.ParseError) as e:
        fail(f"cannot parse {pvd}: {e}")
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        fail(f"{pvd} is not a VTKFile of type Collection")
    datasets = root.findall("./Collection/DataSet")
    if not datasets:
        fail(f"{pvd} lists no DataSet entries")

    times, counts = [], []
    for ds in datasets:
        name, step = ds.get("file"), ds.get("timestep")
        if name is None or step is None:
            fail(f"{pvd}: a DataSet lacks a file or timestep attribute")
        try:
            t = float(step)
        except ValueError:
            fail(f"{pvd}: timestep {step!r} is not a number")
        if t != t or t in (float("inf"), float("-inf")):
            fail(f"{pvd}: timestep of {name} is not finite")
        path = os.path.join(directory, name)
        counts.append(check_frame(meshio, np, path))
        times.append(t)

    print(
        f"OK: {len(datasets)} frames in {pvd}, t = {times[0]:g} .. {times[-1]:g}, "
        f"particles {min(counts)}..{max(counts)} (meshio {meshio.__version__})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
