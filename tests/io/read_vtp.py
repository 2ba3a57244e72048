#!/usr/bin/python3
"""Reads a .pvd series and its .vtp files back with VTK's own XML reader and compares them
with the expected values written by the C++ test (tests/io/vtk_writer.test.cpp).

Usage: /usr/bin/python3 read_vtp.py SERIES.pvd EXPECTED.json
Exit status 0 when everything matches, 1 otherwise (with the reason on stderr)."""
import json
import os
import sys
import xml.etree.ElementTree as ET

try:
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
    from vtkmodules.util.numpy_support import vtk_to_numpy
except ImportError as e:  # pragma: no cover
    sys.exit(f"read_vtp.py: VTK for Python is missing ({e}); install python3-vtk9")


def fail(msg):
    print(f"read_vtp.py: {msg}", file=sys.stderr)
    sys.exit(1)


def main():
    pvd, expected_path = sys.argv[1], sys.argv[2]
    with open(expected_path) as f:
        expected = json.load(f)
    datasets = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    if len(datasets) != len(expected["steps"]):
        fail(f"{len(datasets)} data sets in {pvd}, expected {len(expected['steps'])}")
    for ds, exp in zip(datasets, expected["steps"]):
        if abs(float(ds.get("timestep")) - exp["time"]) > 1e-12:
            fail(f"time {ds.get('timestep')} != {exp['time']}")
        path = os.path.join(os.path.dirname(pvd), ds.get("file"))
        reader = vtkXMLPolyDataReader()
        reader.SetFileName(path)
        reader.Update()
        poly = reader.GetOutput()
        if poly.GetNumberOfPoints() != len(exp["points"]):
            fail(f"{path}: {poly.GetNumberOfPoints()} points, expected {len(exp['points'])}")
        if poly.GetNumberOfLines() != exp["lines"]:
            fail(f"{path}: {poly.GetNumberOfLines()} lines, expected {exp['lines']}")
        pts = vtk_to_numpy(poly.GetPoints().GetData())
        for i, p in enumerate(exp["points"]):
            if max(abs(pts[i][k] - p[k]) for k in range(3)) > 1e-12:
                fail(f"{path}: point {i} = {list(pts[i])}, expected {p}")
        pd = poly.GetPointData()
        for name, values in exp["arrays"].items():
            arr = pd.GetArray(name)
            if arr is None:
                fail(f"{path}: no point array {name}")
            got = vtk_to_numpy(arr).reshape(-1)
            if len(got) != len(values):
                fail(f"{path}: array {name} has {len(got)} values, expected {len(values)}")
            worst = max(abs(a - b) for a, b in zip(got, values)) if values else 0.0
            if worst > 1e-12:
                fail(f"{path}: array {name} differs by {worst}")
        # Each line is a polyline through the points of one fibre, in order.
        offset = 0
        for c in range(poly.GetNumberOfCells()):
            ids = poly.GetCell(c).GetPointIds()
            got = [ids.GetId(k) for k in range(ids.GetNumberOfIds())]
            if got != list(range(offset, offset + len(got))):
                fail(f"{path}: line {c} has point ids {got}")
            offset += len(got)
    print(f"read_vtp.py: {len(datasets)} data sets match")


if __name__ == "__main__":
    main()
