#!/usr/bin/python3
"""How many particles of a snapshot are isolated: the share of the particles that individual
(multi-rate) time steps could put on a coarse clock (bench/README.md "Multi-rate stepping and a
removing bin: what they could save, session 12").

  /usr/bin/python3 tools/isolated-fraction.py CASE.yaml out/run/particles/particles_000004.vtp

A particle is isolated at margin s when no other particle (periodic images included) lies within
its magnetic range plus s (centre distance d_ij > cutoff (r_i + r_j) + s, magnetic.cutoff of the
case), no wall within s (cylinder walls of the case: d_axis - R - r_i > s) and it is not captured
(the snapshot's `capture` array is 0). A coarse step of k dt is only safe while no partner can
close the margin s unseen, so s is at least the relative displacement over the coarse step:
s = 2 v dt k for two particles at speed v. Prints, per margin, the isolated share of the particles
and the share of those that also lie in x < x_cut for each x_cut (upstream of a removing bin).
Needs the Debian python (vtk, numpy, scipy: /usr/bin/python3).
"""
import sys

import numpy as np
import yaml
from scipy.spatial import cKDTree
import vtk
from vtk.util.numpy_support import vtk_to_numpy


def load_snapshot(path):
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    o = r.GetOutput()
    pd = o.GetPointData()
    x = vtk_to_numpy(o.GetPoints().GetData()).astype(float)
    arr = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}
    return x, arr


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    case = yaml.safe_load(open(sys.argv[1]))
    x, arr = load_snapshot(sys.argv[2])
    r = arr["radius"].astype(float)
    v = np.linalg.norm(arr["velocity"].astype(float), axis=1)
    cap = arr.get("capture", np.zeros(len(r))).astype(float).reshape(len(r), -1)[:, 0] != 0
    n = len(r)
    cutoff = float(case.get("magnetic", {}).get("cutoff", 0) or 0)
    lo = np.array(case["domain"]["min"], float)
    hi = np.array(case["domain"]["max"], float)
    per = case["domain"].get("periodic", [False] * 3)
    L = hi - lo
    margins = [0.0, 5e-6, 10e-6, 20e-6, 50e-6, 100e-6]
    smax = max(margins)
    reach = max(cutoff, 1.0) * 2 * r.max() + smax
    # periodic images along the periodic axes
    pts, src = [x], [np.arange(n)]
    for d in range(3):
        if per[d]:
            for sgn in (-1, 1):
                sh = np.zeros(3)
                sh[d] = sgn * L[d]
                pts.append(x + sh)
                src.append(np.arange(n))
    P = np.vstack(pts)
    S = np.concatenate(src)
    tree = cKDTree(P)
    # per particle: the smallest d_ij - cutoff (r_i + r_j) over partners (inf when none in reach)
    gap = np.full(n, np.inf)
    for i, nb in enumerate(tree.query_ball_point(x, reach)):
        for k in nb:
            j = S[k]
            if j == i and k < n:
                continue
            d = np.linalg.norm(P[k] - x[i])
            g = d - max(cutoff, 1.0) * (r[i] + r[j])
            if g < gap[i]:
                gap[i] = g
    wgap = np.full(n, np.inf)
    for wdef in case.get("walls", []) or []:
        if wdef.get("type") != "cylinder":
            continue
        c = np.array(wdef["center"], float)
        a = np.array(wdef.get("axis", [0, 0, 1]), float)
        a /= np.linalg.norm(a)
        dx = x - c
        dperp = dx - np.outer(dx @ a, a)
        wg = np.linalg.norm(dperp, axis=1) - float(wdef["radius"]) - r
        wgap = np.minimum(wgap, wg)
    print(f"snapshot {sys.argv[2]}: {n} particles, {int(cap.sum())} captured, magnetic cutoff {cutoff} "
          f"(r_i + r_j); speed median {np.median(v):.3g} m/s, 90th percentile {np.percentile(v, 90):.3g} m/s")
    xs = [2.5e-3, 3.5e-3, 4.5e-3, 5.5e-3]
    print("| margin s (um) | isolated | of them x < " + " | x < ".join(f"{q * 1e3:g} mm" for q in xs) + " |")
    print("|---|---|" + "---|" * len(xs))
    for s in margins:
        iso = (gap > s) & (wgap > s) & ~cap
        row = [f"{100.0 * iso.sum() / max(n, 1):.1f} %"]
        row += [f"{100.0 * (iso & (x[:, 0] < q)).sum() / max(n, 1):.1f} %" for q in xs]
        print(f"| {s * 1e6:g} | " + " | ".join(row) + " |")
    print("particles by x (share of all): " + ", ".join(
        f"x < {q * 1e3:g} mm {100.0 * (x[:, 0] < q).sum() / max(n, 1):.1f} %" for q in xs))


if __name__ == "__main__":
    main()
