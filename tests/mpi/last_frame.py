#!/usr/bin/python3
"""The particles of a run's last particle frame at full precision, for the comparisons of
tests/mpi/mpi.sh: positions and velocities as the Float64 arrays of the frame (read with
tests/tools/vtk_read.py), not the printed digits of particles_final.csv. Its 10 digits of a
position and 7 of a velocity (a step of 1e-8 m/s at 0.05 m/s) are coarser than the limits that
the MPI tests set: a round-off difference that crosses a rounding boundary shows there as a
whole printed digit (measured in mpi_fluid: vz of particle 5, -4.821071e-02 against -4.821070e-02
printed, 7e-11 m/s apart in the frames).

last_frame(DIR) -> {id: (position xyz, velocity xyz)} of DIR/particles.pvd's last time step; a
frame of several pieces (.pvtp, one per rank) is read piece by piece.
"""
import os
import sys
import xml.etree.ElementTree as ET

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tools"))
import vtk_read  # noqa: E402


def last_frame(d):
    c = vtk_read.read_dataset(os.path.join(d, "particles.pvd"))
    t = max(x["timestep"] for x in c["datasets"])
    out = {}
    for x in c["datasets"]:
        if x["timestep"] != t:
            continue
        f = os.path.join(d, x["file"])
        parts = [f]
        if f.endswith(".pvtp"):  # one piece per rank
            parts = [os.path.join(os.path.dirname(f), q.get("Source")) for q in ET.parse(f).getroot().iter("Piece")]
        for q in parts:
            ds = vtk_read.read_dataset(q, keep=True)
            if not ds["npoints"]:
                continue
            arr = {y["name"]: y["values"] for y in ds["point_data"]}
            pts = ds["points"]["values"]
            for k, i in enumerate(arr["id"]):
                if i in out:
                    raise vtk_read.ReadError("%s: particle %s twice in the last frame" % (d, i))
                out[i] = (tuple(pts[3 * k:3 * k + 3]), tuple(arr["velocity"][3 * k:3 * k + 3]))
    return out
