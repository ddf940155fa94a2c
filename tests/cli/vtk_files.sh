#!/bin/bash
# The VTK files of a run, read with VTK's own XML readers (python3-vtk9, tests/tools/vtk_check.py),
# as ParaView reads them:
#   - every file of a magnetic + fluid + FEM run (a short tests/data/cases/hgms-small.yaml), of
#     `magsep field` and of tests/data/cases/walls-small.yaml reads without a warning, and each
#     array in them (name, point/cell/field, type, components) is a row of the table
#     "Arrays of the VTK files" in docs/case-format.md; every row of that table (but the
#     k-epsilon ones) is found in a file: the documentation cannot drift from the files;
#   - walls.vtu against closed forms: planes lie in their plane and are cut by the domain box
#     (area of the cut), boxes have their corners and area, rods their radius and length, an
#     infinite wire the chord of the domain, flags and names those of the case;
#   - the particles' capture flags agree with summary.json and deposit.csv (tests/data/cases/
#     settle-small.yaml, which captures on its wire), material/set names with the case;
#   - output.compress: true gives compressed files (compressor="vtkZLibDataCompressor") that VTK
#     and the stdlib reader tests/tools/vtk_read.py read to exactly the values of the
#     uncompressed run.
. "$(dirname "$0")/lib.sh"
cd "$WORK" || exit 1
if ! "$PY" -c "import vtk" 2>/dev/null; then
    echo "cli_vtk_files: python3-vtk9 is not installed (tools/install-deps.sh): skipped"
    exit 77
fi
VC="$MS_SOURCE_DIR/tests/tools/vtk_check.py"
DOC="$MS_SOURCE_DIR/docs/case-format.md"

sed -e 's/end_time: 2.0e-3/end_time: 2.0e-4/' -e 's/interval: 5.0e-4/interval: 1.0e-4/' "$CASES/hgms-small.yaml" >hg.yaml
run_case hg.yaml hg --threads 1
expect_rc 0 "run hgms-small (short)"
"$MAGSEP" field hg.yaml -o fd --quiet >fd.out 2>fd.err
RC=$?
expect_rc 0 "field hgms-small"
run_case "$CASES/walls-small.yaml" w --threads 1
expect_rc 0 "run walls-small"
run_case "$SETTLE" s --threads 1
expect_rc 0 "run settle-small"
sed 's/^output:/output:\n  compress: true/' "$CASES/walls-small.yaml" >wz.yaml
run_case wz.yaml wz --threads 1
expect_rc 0 "run walls-small with output.compress: true"
sed 's/^output:/output:\n  compress: true/' hg.yaml >hgz.yaml
run_case hgz.yaml hgz --threads 1
expect_rc 0 "run hgms-small (short) with output.compress: true"

# ---- every array documented, every file readable without a warning -----------------------------
files=$(find hg fd w s -name '*.vtp' -o -name '*.vti' -o -name '*.vtu' | sort)
[ "$(echo "$files" | wc -w)" -ge 10 ] && ok || fail "only $(echo "$files" | wc -w) VTK files"
"$PY" "$VC" arrays $files >arrays.tsv 2>arrays.err
RC=$?
expect_rc 0 "VTK reads every file without a warning"
[ -s arrays.err ] && sed 's/^/    | /' arrays.err >&2
"$PY" - "$DOC" arrays.tsv <<'PY' >doc.out 2>&1
import re, sys
doc, tsv = sys.argv[1], sys.argv[2]
text = open(doc).read()
m = re.search(r"^### Arrays of the VTK files\n(.*?)(?=^#)", text, re.S | re.M)
if not m:
    sys.exit("docs/case-format.md has no section '### Arrays of the VTK files'")
rows = {}
for line in m.group(1).splitlines():
    c = [x.strip() for x in re.split(r"(?<!\\)\|", line.strip().strip("|"))]  # (\| is a literal bar)
    if len(c) == 6 and c[0].startswith("`"):
        key = (c[0].strip("`"), c[1], c[2].strip("`"))
        if not c[4]:
            sys.exit("row %s has no unit (use - for none)" % (key,))
        rows[key] = c[3]
VTYPE = {"double": "Float64", "float": "Float32", "int": "Int32", "long long": "Int64", "long": "Int64",
         "unsigned char": "UInt8", "string": "String"}
def doc_key(path):
    if "/particles/" in path and path.endswith(".vtp"): return "particles/*.vtp"
    if "/fluid/" in path and path.endswith(".vti"): return "fluid/*.vti"
    base = path.rsplit("/", 1)[-1]
    if base in ("walls.vtu", "fem.vtu", "field_map.vti"): return base
    sys.exit("no documentation key for %s" % path)
bad, seen = [], set()
for line in open(tsv):
    f, where, name, vt, nc, nt = line.rstrip("\n").split("\t")
    key = (doc_key(f), where, name)
    seen.add(key)
    want = VTYPE.get(vt, vt) + (" x %s" % nc if nc != "1" else "")
    if key not in rows:
        bad.append("%s: %s array %r is not in the table" % (f, where, name))
    elif rows[key] != want:
        bad.append("%s: %s array %r is %s, the table says %s" % (f, where, name, want, rows[key]))
for key in rows:
    if key not in seen and key[2] not in ("k", "epsilon", "nu_t"):
        bad.append("the table lists %s, found in no file" % (key,))
print("%d documented arrays, %d distinct arrays in the files" % (len(rows), len(seen)))
if bad:
    sys.exit("\n".join(sorted(set(bad))))
PY
RC=$?
expect_rc 0 "arrays and docs/case-format.md agree"
sed 's/^/    | /' doc.out

# `magsep help output` names every particle, wall, fluid and FEM array too.
"$MAGSEP" help output >help_output.txt
for a in $(cut -f3 arrays.tsv | sort -u); do
    grep -qw -- "$a" help_output.txt && ok || fail "magsep help output does not name the array '$a'"
done

# ---- walls.vtu against closed forms --------------------------------------------------------------
"$PY" - "$VC" "$CASES/walls-small.yaml" w/walls.vtu <<'PY' >walls.out 2>&1
import importlib.util, math, sys, yaml
spec = importlib.util.spec_from_file_location("vtk_check", sys.argv[1])
V = importlib.util.module_from_spec(spec); spec.loader.exec_module(V)
case = yaml.safe_load(open(sys.argv[2]))
d = V.dump(sys.argv[3])
A = {a["name"]: a["values"] for a in d["arrays"]}
P = d["points"]
lo, hi = case["domain"]["min"], case["domain"]["max"]
L = [h - l for l, h in zip(lo, hi)]
scale = max(L)
sub = lambda a, b: [x - y for x, y in zip(a, b)]
dot = lambda a, b: sum(x * y for x, y in zip(a, b))
cross = lambda a, b: [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
norm = lambda a: math.sqrt(dot(a, a))
def area(ids):  # planar polygon
    s = [0.0, 0.0, 0.0]
    for k in range(len(ids)):
        c = cross(P[ids[k]], P[ids[(k + 1) % len(ids)]])
        s = [x + y for x, y in zip(s, c)]
    return 0.5 * norm(s)
errs = []
def close(what, got, want, tol):
    if abs(got - want) > tol * max(abs(want), 1e-300):
        errs.append("%s: %.12g, expected %.12g" % (what, got, want))
walls = case["walls"]
if A["wall_names"] != [w["name"] for w in walls]:
    errs.append("wall_names %s" % A["wall_names"])
cells = {}
for c, cell in enumerate(d["cells"]):
    cells.setdefault(int(A["wall"][c]), []).append(cell)
    if A["magnetic"][c] != (1 if walls[int(A["wall"][c])].get("magnetic") else 0):
        errs.append("cell %d: magnetic flag %g" % (c, A["magnetic"][c]))
for i, w in enumerate(walls):
    cs = cells.get(i, [])
    ids = sorted({p for cell in cs for p in cell[1:]})
    if not cs:
        errs.append("%s: no cells" % w["name"]); continue
    if w["type"] == "plane":
        n = w["normal"]; nn = norm(n)
        if len(cs) != 1 or cs[0][0] != 7: errs.append("%s: not one polygon" % w["name"]); continue
        for p in ids:
            close("%s: distance of a corner to the plane + 1" % w["name"], 1 + dot(sub(P[p], w["point"]), n) / nn / scale, 1, 1e-12)
            on_face = any(abs(P[p][k] - lo[k]) < 1e-12 * scale or abs(P[p][k] - hi[k]) < 1e-12 * scale for k in range(3))
            inside = all(lo[k] - 1e-12 * scale <= P[p][k] <= hi[k] + 1e-12 * scale for k in range(3))
            if not (on_face and inside): errs.append("%s: corner %s not on the domain's faces" % (w["name"], P[p]))
        # both planes of the case cut every side parallel to z: area = Lx Ly |n| / |n_z|
        close("%s: area" % w["name"], area(cs[0][1:]), L[0] * L[1] * nn / abs(n[2]), 1e-12)
    elif w["type"] == "box":
        if len(cs) != 6 or any(c[0] != 9 for c in cs): errs.append("%s: not 6 quads" % w["name"]); continue
        for k in range(3):
            close("%s: min[%d]" % (w["name"], k), min(P[p][k] for p in ids), w["min"][k], 1e-15)
            close("%s: max[%d]" % (w["name"], k), max(P[p][k] for p in ids), w["max"][k], 1e-15)
        e = sub(w["max"], w["min"])
        close("%s: area" % w["name"], sum(area(c[1:]) for c in cs), 2 * (e[0] * e[1] + e[1] * e[2] + e[2] * e[0]), 1e-12)
    else:
        a = w["axis"]; a = [x / norm(a) for x in a]; r = w["radius"]; ctr = w["center"]
        side = [c for c in cs if c[0] == 9]; caps = [c for c in cs if c[0] == 7]
        ts = []
        for p in ids:
            v = sub(P[p], ctr); t = dot(v, a); ts.append(t)
            close("%s: distance to the axis" % w["name"], norm(sub(v, [t * x for x in a])), r, 1e-12)
        length = w.get("length", 0)
        if length:
            close("%s: length" % w["name"], max(ts) - min(ts), length, 1e-12)
            if len(caps) != 2: errs.append("%s: %d caps, expected 2" % (w["name"], len(caps)))
        else:  # the chord of the axis through the domain box (slabs)
            t0, t1 = -1e300, 1e300
            for k in range(3):
                if abs(a[k]) > 0:
                    s0, s1 = sorted(((lo[k] - ctr[k]) / a[k], (hi[k] - ctr[k]) / a[k]))
                    t0, t1 = max(t0, s0), min(t1, s1)
            close("%s: length (domain chord)" % w["name"], max(ts) - min(ts), t1 - t0, 1e-12)
            length = t1 - t0
            if caps: errs.append("%s: an infinite wire has no caps" % w["name"])
        nseg = len(side)
        close("%s: side area (regular %d-gon prism)" % (w["name"], nseg), sum(area(c[1:]) for c in side),
              nseg * 2 * r * math.sin(math.pi / nseg) * length, 1e-9)
        close("%s: side area vs 2 pi r L" % w["name"], sum(area(c[1:]) for c in side), 2 * math.pi * r * length, 2e-3)
print("%d walls, %d cells, %d points checked" % (len(walls), len(d["cells"]), len(P)))
if errs:
    sys.exit("\n".join(errs))
PY
RC=$?
expect_rc 0 "walls.vtu matches the walls of walls-small.yaml"
sed 's/^/    | /' walls.out

# ---- capture flags and names in the snapshots ----------------------------------------------------
last=$(ls s/particles/*.vtp | sort | tail -1)
"$PY" - "$VC" "$SETTLE" "$last" s <<'PY' >capture.out 2>&1
import csv, importlib.util, json, sys, yaml
spec = importlib.util.spec_from_file_location("vtk_check", sys.argv[1])
V = importlib.util.module_from_spec(spec); spec.loader.exec_module(V)
case = yaml.safe_load(open(sys.argv[2]))
A = {a["name"]: a["values"] for a in V.dump(sys.argv[3])["arrays"]}
cap = json.load(open(sys.argv[4] + "/summary.json"))["capture"]
dep = {int(r["id"]): int(r["on_wire"]) for r in csv.DictReader(open(sys.argv[4] + "/deposit.csv"))}
errs = []
if set(A["capture"]) - {0, 1, 2}: errs.append("capture values %s" % sorted(set(A["capture"])))
got = {int(i): int(c) for i, c in zip(A["id"], A["capture"]) if c > 0}
if len(got) != cap["captured"]: errs.append("%d flagged captured, summary.json says %d" % (len(got), cap["captured"]))
if sum(1 for c in got.values() if c == 2) != cap["on_wire"]: errs.append("on-wire count differs from summary.json")
if {i: int(c == 2) for i, c in got.items()} != dep: errs.append("flags differ from deposit.csv")
if cap["captured"] == 0: errs.append("nothing captured: the check is empty")
if A["material_names"] != [m["name"] for m in case["materials"]]: errs.append("material_names %s" % A["material_names"])
if A["set_names"] != [p["name"] for p in case["particles"]]: errs.append("set_names %s" % A["set_names"])
print("%d captured (%d on the wire) flagged in %s" % (len(got), sum(1 for c in got.values() if c == 2), sys.argv[3]))
if errs: sys.exit("\n".join(errs))
PY
RC=$?
expect_rc 0 "capture flags and names of $last"
sed 's/^/    | /' capture.out

# ---- compressed output ---------------------------------------------------------------------------
nz=0
for f in $(cd w && find . -name '*.vt?' | sort) ; do
    check "wz/$f is compressed" grep -q 'compressor="vtkZLibDataCompressor"' "wz/$f"
    if grep -q compressor= "w/$f"; then fail "w/$f is compressed without output.compress"; else ok; fi
    out=$("$PY" "$VC" same "w/$f" "wz/$f" 2>&1) && ok || fail "VTK: $f compressed differs: $out"
    out=$(vtk_compare "w/$f" "wz/$f" 0 2>&1) && [ "$out" = bitwise ] && ok || fail "vtk_read.py: $f compressed: $out"
    nz=$((nz + 1))
done
for f in $(cd hg && find . -name '*.vt?' | sort) ; do
    out=$("$PY" "$VC" same "hg/$f" "hgz/$f" 2>&1) && ok || fail "VTK: $f compressed differs: $out"
    out=$(vtk_compare "hg/$f" "hgz/$f" 0 2>&1) && [ "$out" = bitwise ] && ok || fail "vtk_read.py: $f compressed: $out"
    nz=$((nz + 1))
done
[ "$nz" -ge 8 ] && ok || fail "only $nz compressed files compared"
big=$(ls hg/field/fem.vtu) ; small=$(ls hgz/field/fem.vtu)
check "compression makes fem.vtu smaller ($(stat -c %s "$small") < $(stat -c %s "$big") bytes)" test "$(stat -c %s "$small")" -lt "$(stat -c %s "$big")"
cmp -s hg/timeseries.csv hgz/timeseries.csv && ok || fail "output.compress changed the results (timeseries.csv)"
finish
