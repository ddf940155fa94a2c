#!/bin/bash
# view.py, the ParaView script of a run (docs/case-format.md, "The output folder"): it is valid
# Python, names the run's own files, which exist, and colours by an array the snapshots hold;
# where ParaView's pvbatch is installed (Debian packages paraview, python3-paraview; xvfb without
# a display) it renders a picture of the run - a PNG of the requested size that shows the
# particles (not one flat colour).
. "$(dirname "$0")/lib.sh"
cd "$WORK" || exit 1
run_case "$SETTLE" s --threads 1
expect_rc 0 "run settle-small"
check "view.py written" test -f s/view.py
"$PY" -m py_compile s/view.py && ok || fail "view.py does not compile"
"$PY" - s <<'PY' >refs.out 2>&1
import ast, os, re, sys
d = sys.argv[1]
src = open(os.path.join(d, "view.py")).read()
files = re.findall(r'os\.path\.join\(HERE, "([^"]+)"\)', src)
missing = [f for f in files if not os.path.isfile(os.path.join(d, f))]
colour = re.search(r'^COLOUR = "([^"]+)"', src, re.M).group(1)
snap = open(os.path.join(d, "particles/particles_000000.vtp"), "rb").read().split(b"<AppendedData")[0].decode()
names = re.findall(r'<DataArray[^>]* Name="([^"]+)"', snap)
print("refers to", files, "colour", colour)
if not files or missing:
    sys.exit("missing files: %s" % missing)
if colour not in names:
    sys.exit("colour array %r is not in the snapshots (%s)" % (colour, names))
for name in ("PVDReader", "Glyph", "XMLUnstructuredGridReader", "SaveScreenshot"):
    if name not in src:
        sys.exit("view.py does not use %s" % name)
PY
RC=$?
expect_rc 0 "view.py refers to files of the run and an array of the snapshots"
sed 's/^/    | /' refs.out
PVBATCH=$(command -v pvbatch || true)
if [ -z "$PVBATCH" ]; then
    echo "paraview: pvbatch not installed (Debian package paraview): the picture is not rendered"
    finish
fi
if ! "$PVBATCH" --version >/dev/null 2>&1 || ! "$PY" -c "import paraview" 2>/dev/null; then
    echo "paraview: pvbatch lacks its Python module (Debian package python3-paraview): the picture is not rendered"
    finish
fi
XV=""
if [ -z "${DISPLAY:-}" ]; then
    if command -v xvfb-run >/dev/null; then XV="xvfb-run -a"
    else echo "paraview: no X display and no xvfb-run (Debian package xvfb): the picture is not rendered"; finish; fi
fi
timeout 240 $XV "$PVBATCH" s/view.py pic.png >pv.out 2>&1
RC=$?
expect_rc 0 "pvbatch view.py pic.png"
[ "$RC" -eq 0 ] || sed 's/^/    | /' pv.out >&2
"$PY" - pic.png <<'PY' >png.out 2>&1
import sys, vtk
r = vtk.vtkPNGReader()
r.SetFileName(sys.argv[1])
r.Update()
img = r.GetOutput()
dims = img.GetDimensions()
a = img.GetPointData().GetScalars()
vals = set()
for i in range(0, a.GetNumberOfTuples(), 97):
    vals.add(tuple(int(a.GetComponent(i, c)) for c in range(min(3, a.GetNumberOfComponents()))))
print("picture %dx%d, %d distinct colours in a sample" % (dims[0], dims[1], len(vals)))
sys.exit(0 if dims[0] == 1200 and dims[1] == 900 and len(vals) > 20 else 1)
PY
RC=$?
expect_rc 0 "the picture is 1200 x 900 and shows something"
sed 's/^/    | /' png.out
finish
