#!/bin/bash
# The output folder of a completed `magsep run` of settle-small, read as a user (or ParaView)
# would: particles.pvd lists every particles/*.vtp in time order and nothing else; each .vtp
# reads back with the independent tests/tools/vtk_read.py, with the arrays id, radius, velocity,
# angular_velocity, force, set, material, capture, the field data material_names and set_names
# and one vertex per particle; the last snapshot holds
# summary.json's "particles"; summary.json says "completed" at end_time; timeseries.csv has the
# documented header and one row per stats interval; case.yaml is the case text and passes
# `magsep check`. No temporary files are left behind.
. "$(dirname "$0")/lib.sh"
cd "$WORK" || exit 1

cp "$SETTLE" settle.yaml
"$MAGSEP" run settle.yaml -o run --threads 1 >run.out 2>run.err
RC=$?
expect_rc 0 "magsep run settle.yaml"
contains run.err "magsep: running 'settle-small' (settle.yaml) -> run/" "progress message"
contains run.err "magsep: done; open run/particles.pvd" "final message"
if grep -q "warning" run.err; then fail "the valid case gave a warning: $(grep warning run.err)"; else ok; fi
for f in particles.pvd timeseries.csv summary.json checkpoint.bin case.yaml; do
    check "run/$f exists and is not empty" [ -s "run/$f" ]
done
left=$(find run -name '*.tmp*' -o -name '.*' -type f | head -n 3)
check "no temporary files left in the output folder ($left)" [ -z "$left" ]

# ---- summary.json ------------------------------------------------------------------------------
check "summary.json: status completed" [ "$(json_get run/summary.json status)" = completed ]
check "summary.json: empty message" [ -z "$(json_get run/summary.json message)" ]
check "summary.json: case name" [ "$(json_get run/summary.json case)" = settle-small ]
check "summary.json: source" [ "$(json_get run/summary.json source)" = settle.yaml ]
check "summary.json: 8000 steps" [ "$(json_get run/summary.json steps)" = 8000 ]
check "summary.json: simulated_time 0.01" [ "$(json_get run/summary.json simulated_time)" = 0.01 ]
check "summary.json: threads 1" [ "$(json_get run/summary.json threads)" = 1 ]
npart=$(json_get run/summary.json particles)
check "summary.json: 300 particles (got $npart)" [ "$npart" = 300 ]

# ---- particles.pvd versus particles/ -----------------------------------------------------------
"$PY" "$VTK_READ" run/particles.pvd >pvd.json 2>pvd.err
RC=$?
expect_rc 0 "vtk_read.py particles.pvd ($(cat pvd.err))"
"$PY" - pvd.json run <<'PYEOF' >pvd.check 2>&1
import json, os, sys
s = json.load(open(sys.argv[1]))
d = s["datasets"]
on_disk = sorted("particles/" + f for f in os.listdir(os.path.join(sys.argv[2], "particles")))
listed = [x["file"] for x in d]
assert s["type"] == "Collection", s["type"]
assert listed == on_disk, "pvd lists %s, the folder holds %s" % (listed, on_disk)
assert all(x["exists"] for x in d), "a listed file is missing"
t = [x["timestep"] for x in d]
assert t == sorted(t) and len(set(t)) == len(t), "timesteps not increasing: %s" % t
assert abs(t[0]) < 1e-15 and abs(t[-1] - 0.01) < 1e-12, "first/last timestep %r %r" % (t[0], t[-1])
# one snapshot per output interval (0.001 s)
assert len(t) == 11, "%d snapshots, expected 11" % len(t)
for k, x in enumerate(t):
    assert abs(x - 0.001 * k) < 1e-12, "snapshot %d at t = %r" % (k, x)
print("ok")
PYEOF
check "particles.pvd lists every snapshot in order: $(cat pvd.check)" [ "$(cat pvd.check)" = ok ]

# ---- every snapshot ----------------------------------------------------------------------------
last=""
for f in run/particles/*.vtp; do
    b=$(basename "$f" .vtp)
    "$PY" "$VTK_READ" "$f" >"$b.json" 2>"$b.err"
    RC=$?
    expect_rc 0 "vtk_read.py $f ($(cat "$b.err"))"
    "$PY" - "$b.json" "$npart" <<'PYEOF' >"$b.check" 2>&1
import json, sys
s = json.load(open(sys.argv[1]))
n = s["npoints"]
assert s["type"] == "PolyData", s["type"]
assert s["points"]["ncomp"] == 3 and s["points"]["type"] == "Float64", s["points"]
want = [("id", "Int64", 1), ("radius", "Float64", 1), ("velocity", "Float64", 3),
        ("angular_velocity", "Float64", 3), ("force", "Float64", 3), ("set", "Int32", 1),
        ("material", "Int32", 1), ("capture", "UInt8", 1)]
got = [(a["name"], a["type"], a["ncomp"]) for a in s["point_data"]]
assert got == want, "point data %s, expected %s" % (got, want)
assert all(a["ntuples"] == n for a in s["point_data"]), "tuple counts differ from npoints"
assert s.get("nverts", 0) in (0, n), "nverts %r for %d points" % (s.get("nverts"), n)
pd = {a["name"]: a for a in s["point_data"]}
if n:
    assert pd["radius"]["min"] >= 0.8e-4 - 1e-12 and pd["radius"]["max"] <= 1.2e-4 + 1e-12, "radius range %r..%r" % (pd["radius"]["min"], pd["radius"]["max"])
    assert pd["set"]["min"] == 0 and pd["set"]["max"] == 0, "set index"
    assert pd["material"]["min"] == 0 and pd["material"]["max"] == 0, "material index (glass = 0)"
    assert pd["id"]["min"] >= 0, "negative id"
    assert pd["capture"]["min"] >= 0 and pd["capture"]["max"] <= 2, "capture state"
assert [f["name"] for f in s["field_data"]] == ["material_names", "set_names"], s["field_data"]
assert s["field_data"][0]["values"] == ["glass", "steel"] and s["field_data"][1]["values"] == ["beads"], s["field_data"]
print(n)
PYEOF
    cnt=$(cat "$b.check")
    case "$cnt" in
        '' | *[!0-9]*) fail "$f: $cnt" ;;
        *) ok ;;
    esac
    last=$cnt
done
check "the last snapshot holds summary.json's particles ($last vs $npart)" [ "$last" = "$npart" ]

# ---- timeseries.csv ----------------------------------------------------------------------------
head -n 1 run/timeseries.csv >ts.header
check "timeseries.csv header" [ "$(cat ts.header)" = "step,time,particles,inserted,removed,kinetic_energy,rotational_energy,elastic_energy,contacts,wall_contacts,max_overlap,momentum_x,momentum_y,momentum_z,list_builds" ]
rows=$(($(wc -l <run/timeseries.csv) - 1))
check "timeseries.csv: 41 rows (every 200 steps from 0 to 8000; got $rows)" [ "$rows" = 41 ]
check "timeseries.csv: last row is step 8000" [ "$(tail -n 1 run/timeseries.csv | cut -d, -f1)" = 8000 ]
bad=$(awk -F, 'NR > 1 && NF != 15' run/timeseries.csv | head -n 2)
check "timeseries.csv: 15 columns in every row ($bad)" [ -z "$bad" ]
# The beads do touch the walls and each other before the end (the case exercises contacts).
check "timeseries.csv: particle and wall contacts occur" awk -F, 'NR > 1 && $9 > 0 && $10 > 0 {f = 1} END {exit !f}' run/timeseries.csv

# ---- case.yaml ---------------------------------------------------------------------------------
check "case.yaml is the case text" cmp run/case.yaml settle.yaml
(cd run && "$MAGSEP" check case.yaml >../check.out 2>../check.err)
RC=$?
expect_rc 0 "magsep check case.yaml"
contains check.out "case.yaml: ok (case 'settle-small': 2 materials, 2 walls, 1 particle sets, dt = 1.25e-06 s, end_time = 0.01 s)" "magsep check case.yaml"

# ---- default output folder: out/<case name>/ -----------------------------------------------------
sed 's/^  end_time: .*/  end_time: 0.001/' settle.yaml >short.yaml
"$MAGSEP" run short.yaml --threads 1 >short.out 2>short.err
RC=$?
expect_rc 0 "magsep run short.yaml (no -o)"
contains short.err "-> out/settle-small/" "the default output folder is announced"
check "without -o the output goes to out/settle-small/" [ "$(json_get out/settle-small/summary.json status 2>/dev/null)" = completed ]

finish
