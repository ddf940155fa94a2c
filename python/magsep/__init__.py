"""Python interface to magsep (docs/python.md).

Edit and run cases, run sweeps, and load what a run wrote:

    import magsep
    case = magsep.Case.load("examples/single-wire-parallel.yaml")
    case.set("numerics.end_time", 2e-3)
    run = magsep.run(case, "out/short", threads=2)
    run.timeseries          # pandas DataFrame of timeseries.csv
    run.capture             # capture.csv
    snap = run.snapshot(-1) # the last particle snapshot: dict of NumPy arrays (needs python3-vtk9)

The simulation itself is the magsep program, found through the MAGSEP environment variable, the
`binary` argument, or `magsep` on PATH. Nothing here reimplements the simulator; the files are
read as documented in docs/case-format.md ("The output folder").
"""
import copy
import json
import os
import re
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import yaml

__all__ = ["Case", "Run", "MagsepError", "run", "sweep", "check", "find_binary"]
__version__ = "0.1.0"


class MagsepError(RuntimeError):
    """magsep exited with an error; .returncode and .stderr hold what it said."""

    def __init__(self, msg, returncode=None, stderr=""):
        super().__init__(msg)
        self.returncode = returncode
        self.stderr = stderr


def find_binary(binary=None):
    """The magsep program: `binary`, else $MAGSEP, else `magsep` on PATH."""
    b = binary or os.environ.get("MAGSEP") or shutil.which("magsep")
    if not b or not (os.path.isfile(b) and os.access(b, os.X_OK)):
        raise MagsepError("cannot find the magsep program: give binary=..., set MAGSEP, or put magsep on PATH"
                          + (" (%r is not an executable file)" % b if b else ""))
    return b


# ---- key paths: "particles[0].insert.count" ---------------------------------------------------
_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _split(path):
    parts, pos = [], 0
    for m in _PART.finditer(path):
        if m.start() != pos and path[pos:m.start()] != ".":
            raise KeyError("bad key path %r" % path)
        parts.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    if not parts or pos != len(path):
        raise KeyError("bad key path %r" % path)
    return parts


class Case:
    """A case file as a YAML document (a dict), with key-path access and a link to its folder.

    Relative file names in a case (field maps, meshes) are relative to the case file's folder;
    run() therefore writes an edited case next to the original, runs it and removes it.
    """

    def __init__(self, data, source=None):
        self.data = data
        self.source = os.path.abspath(source) if source else None

    @classmethod
    def load(cls, path):
        with open(path) as f:
            return cls(yaml.safe_load(f), path)

    @classmethod
    def from_text(cls, text, folder=None):
        return cls(yaml.safe_load(text), os.path.join(folder, "case.yaml") if folder else None)

    @classmethod
    def default(cls, binary=None):
        """The built-in default case (`magsep run --print-default`)."""
        out = subprocess.run([find_binary(binary), "run", "--print-default"], capture_output=True, text=True)
        if out.returncode:
            raise MagsepError(out.stderr.strip(), out.returncode, out.stderr)
        return cls.from_text(out.stdout)

    @property
    def name(self):
        return self.data.get("name", "case")

    def copy(self):
        return Case(copy.deepcopy(self.data), self.source)

    def get(self, path, default=None):
        node = self.data
        for p in _split(path):
            try:
                node = node[p]
            except (KeyError, IndexError, TypeError):
                return default
        return node

    def set(self, path, value):
        """Set the key at `path` ("numerics.dt", "particles[0].insert.count"), creating maps on
        the way; list items must exist. Returns self, so that calls chain."""
        parts = _split(path)
        node = self.data
        for p, nxt in zip(parts[:-1], parts[1:]):
            if isinstance(p, int):
                node = node[p]
            else:
                if p not in node or node[p] is None:
                    node[p] = [] if isinstance(nxt, int) else {}
                node = node[p]
        node[parts[-1]] = value
        return self

    def text(self):
        return yaml.safe_dump(self.data, sort_keys=False, default_flow_style=None)

    def save(self, path):
        with open(path, "w") as f:
            f.write(self.text())
        return path

    def _write_temp(self):
        folder = os.path.dirname(self.source) if self.source else tempfile.gettempdir()
        fd, path = tempfile.mkstemp(prefix=".magsep-%s-" % re.sub(r"[^A-Za-z0-9_-]", "_", self.name),
                                    suffix=".yaml", dir=folder)
        with os.fdopen(fd, "w") as f:
            f.write(self.text())
        return path


def _case_file(case):
    """(path to a case file, temporary?) for a Case or a file name."""
    if isinstance(case, Case):
        return case._write_temp(), True
    return os.fspath(case), False


def check(case, binary=None):
    """`magsep check`: None if the case is valid, else raises MagsepError with every message."""
    path, tmp = _case_file(case)
    try:
        out = subprocess.run([find_binary(binary), "check", path], capture_output=True, text=True)
    finally:
        if tmp:
            os.unlink(path)
    if out.returncode:
        raise MagsepError(out.stderr.strip(), out.returncode, out.stderr)


def run(case, out, threads=None, restart=False, quiet=True, binary=None, log=None):
    """Run a case (a Case or a case file) into the folder `out` and return its Run.

    threads: OpenMP threads (None: magsep's default); restart: continue from out/checkpoint.bin;
    log: a file name for magsep's stderr (progress lines when not quiet). Raises MagsepError if
    the run fails (the folder then still holds what was written, and summary.json says why).
    """
    path, tmp = _case_file(case)
    cmd = [find_binary(binary), "run", path]
    cmd += ["--restart", os.fspath(out)] if restart else ["-o", os.fspath(out)]
    if threads:
        cmd += ["--threads", str(int(threads))]
    if quiet:
        cmd.append("--quiet")
    try:
        if log:
            with open(log, "w") as lf:
                p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=lf, text=True)
            err = open(log).read()
        else:
            p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            err = p.stderr
    finally:
        if tmp:
            os.unlink(path)
    if p.returncode:
        raise MagsepError("magsep run failed (exit %d): %s" % (p.returncode, err.strip()), p.returncode, err)
    return Run(out)


def sweep(case, values, out, zip=False, jobs=None, threads=None, binary=None):
    """`magsep sweep`: every combination (zip=True: the i-th of each) of the values given per key,
    e.g. {"numerics.dt": [1e-6, 2e-6], "materials[1].susceptibility": [0.5, 1.0]}.

    Returns (table, runs): sweep.csv as a DataFrame and the Run of each variant (in its order).
    """
    path, tmp = _case_file(case)
    cmd = [find_binary(binary), "sweep", path, "-o", os.fspath(out)]
    for k, vs in values.items():
        cmd += ["--set", "%s=%s" % (k, ",".join(_yaml_scalar(v) for v in vs))]
    if zip:
        cmd.append("--zip")
    if jobs:
        cmd += ["--jobs", str(int(jobs))]
    if threads:
        cmd += ["--threads", str(int(threads))]
    try:
        p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    finally:
        if tmp:
            os.unlink(path)
    table_path = os.path.join(out, "sweep.csv")
    if p.returncode and not os.path.isfile(table_path):
        raise MagsepError("magsep sweep failed (exit %d): %s" % (p.returncode, p.stderr.strip()), p.returncode, p.stderr)
    table = pd.read_csv(table_path)
    runs = [Run(os.path.join(out, d)) for d in table["dir"]] if "dir" in table else []
    if p.returncode:
        raise MagsepError("magsep sweep: some variants failed (exit %d): %s" % (p.returncode, p.stderr.strip()),
                          p.returncode, p.stderr)
    return table, runs


def _yaml_scalar(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    s = str(v)
    if "," in s:
        raise ValueError("sweep values cannot contain ',': %r" % s)
    return s


# ---- a run's output ---------------------------------------------------------------------------
class Run:
    """The output folder of a run (docs/case-format.md, "The output folder").

    Tables are pandas DataFrames read on first use: timeseries, capture, aggregates, buildup,
    aggregate_sizes, deposit, particles_final; summary is a dict; case a Case. Particle snapshots
    (and walls) come as dicts of NumPy arrays through VTK's reader (python3-vtk9).
    """

    _TABLES = {"timeseries": "timeseries.csv", "capture": "capture.csv", "aggregates": "aggregates.csv",
               "buildup": "buildup.csv", "aggregate_sizes": "aggregate_sizes.csv", "deposit": "deposit.csv",
               "particles_final": "particles_final.csv"}

    def __init__(self, folder):
        self.folder = os.fspath(folder)
        if not os.path.isdir(self.folder):
            raise MagsepError("%s is not a run folder" % self.folder)
        self._cache = {}

    def __repr__(self):
        return "magsep.Run(%r)" % self.folder

    def path(self, name):
        return os.path.join(self.folder, name)

    def __getattr__(self, name):
        if name in Run._TABLES:
            if name not in self._cache:
                p = self.path(Run._TABLES[name])
                if not os.path.isfile(p):
                    raise MagsepError("%s: no %s (analysis off, or the run did not get that far)" % (self.folder, Run._TABLES[name]))
                self._cache[name] = pd.read_csv(p)
            return self._cache[name]
        raise AttributeError(name)

    @property
    def summary(self):
        with open(self.path("summary.json")) as f:
            return json.load(f)

    @property
    def case(self):
        return Case.load(self.path("case.yaml"))

    def series(self, name="particles.pvd"):
        """[(time [s], file path)] of a .pvd series (particles.pvd, fluid.pvd)."""
        root = ET.parse(self.path(name)).getroot()
        base = os.path.dirname(self.path(name))
        return [(float(d.get("timestep")), os.path.join(base, d.get("file"))) for d in root.iter("DataSet")]

    @property
    def times(self):
        """Times of the particle snapshots, s."""
        return np.array([t for t, _ in self.series()])

    def snapshot(self, i=-1):
        """Particle snapshot i (negative: from the end) as a dict: "points" (n x 3, m), every
        point array by name ("radius", "velocity", ..., shape n or n x 3), "time" (s), and the
        field data ("material_names", "set_names") as lists of str."""
        t, f = self.series()[i]
        d = read_vtk(f)
        d["time"] = t
        return d

    def walls(self):
        """walls.vtu as a dict: "points", "cells" (list of point-id lists), "cell_types", the cell
        arrays ("wall", "magnetic") and "wall_names"."""
        return read_vtk(self.path("walls.vtu"))


def read_vtk(path):
    """A VTK XML file (.vtp, .vtu, .vti, .pvtp) as a dict of NumPy arrays (needs python3-vtk9)."""
    try:
        import vtk
        from vtk.util.numpy_support import vtk_to_numpy
    except ImportError as e:  # pragma: no cover
        raise MagsepError("reading VTK files needs VTK's Python module (Debian: python3-vtk9): %s" % e)
    readers = {".vtp": vtk.vtkXMLPolyDataReader, ".vtu": vtk.vtkXMLUnstructuredGridReader,
               ".vti": vtk.vtkXMLImageDataReader, ".pvtp": vtk.vtkXMLPPolyDataReader}
    ext = os.path.splitext(path)[1]
    if ext not in readers:
        raise MagsepError("%s: not a VTK XML file" % path)
    r = readers[ext]()
    r.SetFileName(path)
    r.Update()
    ds = r.GetOutput()
    out = {}
    if hasattr(ds, "GetPoints") and ds.GetPoints() is not None and ds.GetNumberOfPoints():
        out["points"] = vtk_to_numpy(ds.GetPoints().GetData()).copy()
    elif hasattr(ds, "GetPoints"):
        out["points"] = np.zeros((0, 3))
    for data in (ds.GetPointData(), ds.GetCellData()):
        for k in range(data.GetNumberOfArrays()):
            a = data.GetArray(k)
            out[a.GetName()] = vtk_to_numpy(a).copy() if a.GetNumberOfTuples() else np.zeros(
                (0,) if a.GetNumberOfComponents() == 1 else (0, a.GetNumberOfComponents()))
    fd = ds.GetFieldData()
    for k in range(fd.GetNumberOfArrays()):
        a = fd.GetAbstractArray(k)
        if isinstance(a, vtk.vtkStringArray):
            out[a.GetName()] = [a.GetValue(j) for j in range(a.GetNumberOfValues())]
    if ext == ".vtu":
        cells, types = [], []
        for c in range(ds.GetNumberOfCells()):
            ids = vtk.vtkIdList()
            ds.GetCellPoints(c, ids)
            cells.append([ids.GetId(j) for j in range(ids.GetNumberOfIds())])
            types.append(ds.GetCellType(c))
        out["cells"] = cells
        out["cell_types"] = np.array(types, dtype=np.uint8)
    return out
