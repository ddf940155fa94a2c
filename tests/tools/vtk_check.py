#!/usr/bin/python3
"""Read magsep's VTK files with VTK's own XML readers (python3-vtk9) and report their arrays.

A second, independent reader beside tests/tools/vtk_read.py (which decodes the format by hand):
this is what ParaView does when it opens the files. Any warning or error that VTK prints while
reading counts as a failure.

usage:
  vtk_check.py arrays FILE...      one line per array: FILE<TAB>where<TAB>name<TAB>type<TAB>ncomp<TAB>ntuples
                                   (where: point, cell, field); exit 2 on a warning or a read error
  vtk_check.py same A B            A and B hold the same points, cells and arrays, value for value
                                   (e.g. a compressed file and its uncompressed twin); exit 1 if not
  vtk_check.py dump FILE           JSON: points, cells (connectivity per cell) and every array's values
Exit status: 0 ok, 1 a difference (same), 2 unreadable or VTK warned, 3 VTK missing.
"""
import json
import os
import sys

try:
    import vtk
except ImportError:
    sys.stderr.write("vtk_check: python3-vtk9 is not installed\n")
    sys.exit(3)

READERS = {
    ".vtp": vtk.vtkXMLPolyDataReader,
    ".vti": vtk.vtkXMLImageDataReader,
    ".vtu": vtk.vtkXMLUnstructuredGridReader,
    ".pvtp": vtk.vtkXMLPPolyDataReader,
}



class Failure(Exception):
    pass


def read(path):
    ext = os.path.splitext(path)[1]
    if ext not in READERS:
        raise Failure("%s: not a VTK XML dataset file" % path)
    if not os.path.isfile(path):
        raise Failure("%s: no such file" % path)
    log = vtk.vtkStringOutputWindow()  # collects whatever VTK would print
    vtk.vtkOutputWindow.SetInstance(log)
    r = READERS[ext]()
    r.SetFileName(path)
    r.Update()
    msg = log.GetOutput().strip()
    if msg:
        raise Failure("%s: VTK reported: %s" % (path, msg))
    if r.GetErrorCode() != 0:
        raise Failure("%s: VTK error code %d" % (path, r.GetErrorCode()))
    return r.GetOutput()


def arrays(ds):
    out = []
    for where, data in (("point", ds.GetPointData()), ("cell", ds.GetCellData()), ("field", ds.GetFieldData())):
        for i in range(data.GetNumberOfArrays()):
            a = data.GetAbstractArray(i)
            out.append((where, a.GetName(), a.GetDataTypeAsString(), a.GetNumberOfComponents(),
                        a.GetNumberOfTuples(), a))
    return out


def values(a):
    if isinstance(a, vtk.vtkStringArray):
        return [a.GetValue(i) for i in range(a.GetNumberOfValues())]
    n = a.GetNumberOfTuples() * a.GetNumberOfComponents()
    return [a.GetComponent(i // a.GetNumberOfComponents(), i % a.GetNumberOfComponents()) for i in range(n)]


def geometry(ds):
    pts = []
    if ds.GetNumberOfPoints():
        for i in range(ds.GetNumberOfPoints()):
            pts.append(list(ds.GetPoint(i)))
    cells = []
    for c in range(ds.GetNumberOfCells()):
        ids = vtk.vtkIdList()
        ds.GetCellPoints(c, ids)
        cells.append([ds.GetCellType(c)] + [ids.GetId(k) for k in range(ids.GetNumberOfIds())])
    return pts, cells


def dump(path):
    ds = read(path)
    pts, cells = geometry(ds)
    return {
        "class": ds.GetClassName(),
        "npoints": ds.GetNumberOfPoints(),
        "ncells": ds.GetNumberOfCells(),
        "points": pts,
        "cells": cells,
        "arrays": [{"where": w, "name": n, "type": t, "ncomp": c, "ntuples": k, "values": values(a)}
                   for w, n, t, c, k, a in arrays(ds)],
    }


def main(argv):
    if len(argv) < 3 or argv[1] not in ("arrays", "same", "dump"):
        sys.stderr.write(__doc__)
        return 2
    try:
        if argv[1] == "arrays":
            for f in argv[2:]:
                for w, n, t, c, k, _ in arrays(read(f)):
                    print("%s\t%s\t%s\t%s\t%d\t%d" % (f, w, n, t, c, k))
            return 0
        if argv[1] == "dump":
            json.dump(dump(argv[2]), sys.stdout)
            sys.stdout.write("\n")
            return 0
        if len(argv) != 4:
            sys.stderr.write(__doc__)
            return 2
        a, b = dump(argv[2]), dump(argv[3])
        for key in ("class", "npoints", "ncells", "points", "cells"):
            if a[key] != b[key]:
                print("differ in %s" % key)
                return 1
        la = [(x["where"], x["name"], x["type"], x["ncomp"], x["ntuples"]) for x in a["arrays"]]
        lb = [(x["where"], x["name"], x["type"], x["ncomp"], x["ntuples"]) for x in b["arrays"]]
        if la != lb:
            print("arrays differ: %s vs %s" % (la, lb))
            return 1
        for x, y in zip(a["arrays"], b["arrays"]):
            if x["values"] != y["values"]:
                print("array %s differs" % x["name"])
                return 1
        print("same: %d points, %d cells, %d arrays" % (a["npoints"], a["ncells"], len(la)))
        return 0
    except Failure as e:
        sys.stderr.write("vtk_check: %s\n" % e)
        return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
