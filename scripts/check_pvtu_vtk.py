#!/usr/bin/env python3
"""Check a series written in pieces (`sph run --pieces`) with VTK's own parallel reader.

Usage: python3 scripts/check_pvtu_vtk.py PIECES_DIR GATHERED_DIR

Both directories hold a `series.pvd` of the same run: PIECES_DIR written with `--pieces` (its
entries are `.pvtu` files naming one `.vtu` per rank), GATHERED_DIR written whole (its entries
are `.vtu`). Every `.pvtu` is read with `vtkXMLPUnstructuredGridReader` (what ParaView uses), every
`.vtu` with `vtkXMLUnstructuredGridReader`; the two must list the same times and, frame by frame,
the same particles: the same rows (x, y, z, velocity, density, pressure) bit for bit, compared as
sorted sets because the pieces hold each rank's particles. Prints one OK line and exits 0, or
prints what is wrong and exits 1. Needs VTK's Python package (`pip install vtk`).
"""

import os
import sys
import xml.etree.ElementTree as ET


def fail(message):
    print(f"FAIL: {message}", file=sys.stderr)
    sys.exit(1)


def series(directory):
    path = os.path.join(directory, "series.pvd")
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        fail(f"cannot read {path}: {e}")
    return [
        (float(d.get("timestep")), os.path.join(directory, d.get("file")))
        for d in root.iter("DataSet")
    ]


def rows(vtk, numpy_support, np, reader_class, path):
    reader = reader_class()
    reader.SetFileName(path)
    reader.Update()
    grid = reader.GetOutput()
    if grid is None or grid.GetPoints() is None:
        fail(f"VTK read no points from {path}")
    n = grid.GetNumberOfPoints()
    columns = [numpy_support.vtk_to_numpy(grid.GetPoints().GetData()).reshape(n, 3)]
    data = grid.GetPointData()
    for name, comps in (("velocity", 3), ("density", 1), ("pressure", 1)):
        array = data.GetArray(name)
        if array is None:
            fail(f"{path}: point data `{name}` is missing")
        if array.GetNumberOfComponents() != comps:
            fail(f"{path}: `{name}` has {array.GetNumberOfComponents()} components, expected {comps}")
        columns.append(numpy_support.vtk_to_numpy(array).reshape(n, comps))
    table = np.ascontiguousarray(np.hstack(columns).astype(np.float32))
    # Sort on the raw bits: a total order that compares the exact values.
    bits = table.view(np.uint32)
    order = np.lexsort(bits.T[::-1])
    return bits[order]


def main():
    if len(sys.argv) != 3:
        fail("usage: check_pvtu_vtk.py PIECES_DIR GATHERED_DIR")
    try:
        import numpy as np
        import vtk
        from vtk.util import numpy_support
    except ImportError as e:
        fail(f"VTK's Python package is not installed ({e})")
    pieces, gathered = series(sys.argv[1]), series(sys.argv[2])
    if not pieces:
        fail(f"{sys.argv[1]}/series.pvd lists no frames")
    if [t for t, _ in pieces] != [t for t, _ in gathered]:
        fail("the two series list different times")
    particles = 0
    for (t, piece_path), (_, whole_path) in zip(pieces, gathered):
        if not piece_path.endswith(".pvtu"):
            fail(f"{piece_path} is not a .pvtu")
        a = rows(vtk, numpy_support, np, vtk.vtkXMLPUnstructuredGridReader, piece_path)
        b = rows(vtk, numpy_support, np, vtk.vtkXMLUnstructuredGridReader, whole_path)
        if a.shape != b.shape:
            fail(f"t = {t}: {piece_path} has {a.shape[0]} particles, {whole_path} {b.shape[0]}")
        if not np.array_equal(a, b):
            fail(f"t = {t}: {piece_path} and {whole_path} hold different particles")
        particles = a.shape[0]
    print(
        f"OK: VTK's parallel reader reads {len(pieces)} frames in pieces, "
        f"{particles} particles each, identical to the gathered series"
    )


if __name__ == "__main__":
    main()
