#!/usr/bin/python3
"""Test of the Python package python/magsep (ctest python_magsep; docs/python.md).

Run with the package importable (PYTHONPATH=python, or installed) and MAGSEP naming the binary.
A tiny case (tests/data/cases/settle-small.yaml, shortened with Case.set) is run through the
package, and everything it loads is compared with an independent reading of the same files
(the csv and json modules, and tests/tools/vtk_read.py, which decodes the VTK files by hand):
  - Case: key-path get/set (maps and list items), the edited case is the one that ran
    (case.yaml of the run), check() accepts it and rejects a bad value with magsep's message;
  - Run: timeseries, capture, aggregates, buildup, aggregate_sizes, deposit, particles_final
    equal the CSV files value for value; summary equals summary.json; the snapshot times are the
    .pvd's; snapshot(-1) equals the VTK file's arrays (vtk_read.py), walls() names the walls;
  - sweep(): two variants, sweep.csv as a DataFrame, each variant's Run with its dt.
Exit status 0 when every check passes.
"""
import csv
import importlib.util
import json
import math
import os
import shutil
import sys
import tempfile

try:
    import numpy as np
    import pandas  # noqa: F401
    import vtk  # noqa: F401
    import yaml  # noqa: F401
except ImportError as e:
    print("python_magsep: %s (python3-numpy, -pandas, -yaml, -vtk9: tools/install-deps.sh): skipped" % e)
    sys.exit(77)

import magsep

SRC = os.environ["MS_SOURCE_DIR"]
CASE = os.path.join(SRC, "tests/data/cases/settle-small.yaml")
fails = []


def check(cond, what):
    if not cond:
        fails.append(what)
        print("FAIL:", what, file=sys.stderr)


spec = importlib.util.spec_from_file_location("vtk_read", os.path.join(SRC, "tests/tools/vtk_read.py"))
VR = importlib.util.module_from_spec(spec)
spec.loader.exec_module(VR)

work = tempfile.mkdtemp(prefix="magsep-python-")
try:
    # ---- Case ------------------------------------------------------------------------------
    c = magsep.Case.load(CASE)
    check(c.get("numerics.dt") == 1.25e-6, "get numerics.dt: %r" % c.get("numerics.dt"))
    check(c.get("particles[0].insert.count") == 300, "get particles[0].insert.count")
    check(c.get("no.such.key", 7) == 7, "get of a missing key gives the default")
    c.set("numerics.end_time", 2.5e-4).set("output.interval", 1.25e-4).set("output.stats_interval", 2.5e-5).set("particles[0].insert.count", 40)
    check(c.get("particles[0].insert.count") == 40, "set a list item's key")
    magsep.check(c)
    bad = c.copy().set("numerics.dt", -1.0)
    try:
        magsep.check(bad)
        check(False, "check() accepted numerics.dt = -1")
    except magsep.MagsepError as e:
        check("numerics.dt" in str(e) and e.returncode == 2, "check() message: %s" % e)
    check(c.get("numerics.dt") == 1.25e-6, "copy() is independent")

    # ---- run -------------------------------------------------------------------------------
    out = os.path.join(work, "run")
    r = magsep.run(c, out, threads=1)
    check(isinstance(r, magsep.Run), "run() returns a Run")
    check(r.case.get("particles[0].insert.count") == 40, "the edited case is the one that ran")
    check(not [f for f in os.listdir(os.path.dirname(CASE)) if f.startswith(".magsep-")], "temporary case file left behind")
    summ = json.load(open(os.path.join(out, "summary.json")))
    check(r.summary == summ, "summary == summary.json")
    check(summ["status"] == "completed", "status %s" % summ["status"])

    for name, fname in magsep.Run._TABLES.items():
        df = getattr(r, name)
        rows = list(csv.reader(open(os.path.join(out, fname))))
        check(list(df.columns) == rows[0], "%s: columns %s" % (name, list(df.columns)))
        check(len(df) == len(rows) - 1, "%s: %d rows, the file %d" % (name, len(df), len(rows) - 1))
        for j, col in enumerate(rows[0]):
            for i, row in enumerate(rows[1:]):
                v = df[col].iloc[i]
                try:
                    ok = float(row[j]) == float(v) or (math.isnan(float(row[j])) and math.isnan(float(v)))
                except ValueError:
                    ok = str(v) == row[j]
                if not ok:
                    check(False, "%s[%s][%d] = %r, the file %r" % (name, col, i, v, row[j]))
                    break
    check(len(r.timeseries) >= 3 and r.timeseries["step"].iloc[-1] == 200, "timeseries ends at step 200")

    pvd = VR.read_dataset(os.path.join(out, "particles.pvd"))
    check(list(r.times) == [d["timestep"] for d in pvd["datasets"]], "snapshot times %s" % list(r.times))
    snap = r.snapshot(-1)
    captured = []
    orig = VR.summarize
    def grab(elem, app, endian, n, where):
        s, values = orig(elem, app, endian, n, where)
        captured.append((s["name"], s["ncomp"], values))
        return s, values
    VR.summarize = grab
    last = VR.read_dataset(os.path.join(out, pvd["datasets"][-1]["file"]))
    VR.summarize = orig
    n = last["npoints"]
    check(snap["points"].shape == (n, 3), "points shape %s" % (snap["points"].shape,))
    for name, ncomp, values in captured:
        if name in ("connectivity", "offsets"):
            continue
        key = "points" if name == "Points" else name
        want = np.array(values).reshape((n, ncomp) if ncomp > 1 else (n,))
        check(key in snap and np.array_equal(snap[key], want), "snapshot array %s differs from the file" % name)
    check(snap["material_names"] == ["glass", "steel"], "material_names %s" % snap.get("material_names"))
    check(snap["set_names"] == ["beads"], "set_names %s" % snap.get("set_names"))
    check(snap["time"] == r.times[-1], "snapshot time")
    w = r.walls()
    check(w["wall_names"] == ["box", "wire"], "wall_names %s" % w.get("wall_names"))
    check(len(w["cells"]) == len(w["wall"]) and set(w["wall"]) == {0, 1}, "walls cells")

    # ---- sweep -----------------------------------------------------------------------------
    table, runs = magsep.sweep(c, {"numerics.dt": [1.25e-6, 2.5e-6]}, os.path.join(work, "sweep"), jobs=1, threads=1)
    check(len(table) == 2 and list(table["status"]) == ["completed", "completed"], "sweep table %s" % table.to_dict())
    check([x.case.get("numerics.dt") for x in runs] == [1.25e-6, 2.5e-6], "sweep variants' dt")
    check([x.timeseries["time"].iloc[-1] for x in runs] == [2.5e-4, 2.5e-4], "sweep variants ran to end_time")
    check(runs[1].timeseries["step"].iloc[-1] == 100, "dt 2.5e-6: 100 steps")
finally:
    if fails:
        print("python_magsep: %d checks FAILED (work folder kept: %s)" % (len(fails), work), file=sys.stderr)
    else:
        shutil.rmtree(work)
        print("python_magsep: all checks passed (package %s from %s)" % (magsep.__version__, os.path.dirname(magsep.__file__)))
sys.exit(1 if fails else 0)
