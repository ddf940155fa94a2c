#!/bin/bash
# The overlap warning (docs/models.md "Overlap warning"), on settle-small cut to 4 ms (the beads'
# first impacts on the wire and on each other):
#   - as it is (E = 1e7 Pa: overlaps below 4%): no warning in the log, summary.json "overlap"
#     says warned false with a max below 5%, "warning_messages" is empty;
#   - the beads softened to E = 1e6 Pa (overlaps ~ E^-2/5: 2.5 times larger): exactly one
#     warning line with the step, time, overlap, the two particles and their material and what
#     to do; summary.json holds the same contact (ids of particles that exist, material glass)
#     and the message; time-series rows before that step stay at or below 5%; the run's maximum
#     is at least the warning's overlap, every row's and the overlap computed here from the final
#     positions (particles_final.csv, periodic along y);
#   - the same on 2 threads and (with mpirun) on 2 ranks against 1 rank: the same record;
#   - numerics.overlap_warning: 0 switches it off; 0.03 with particle_contacts false names the wall.
. "$(dirname "$0")/lib.sh"
cd "$WORK" || exit 1

sed -e 's/^  end_time: .*/  end_time: 0.004/' "$SETTLE" > stiff.yaml
sed -e 's/youngs_modulus: 1.0e7 /youngs_modulus: 1.0e6 /' stiff.yaml > soft.yaml
check "soft.yaml softens the beads" grep -q "youngs_modulus: 1.0e6 " soft.yaml

# overlap_json DIR: summary.json's "overlap" section as one line of JSON
overlap_json() { "$PY" -c 'import json,sys; print(json.dumps(json.load(open(sys.argv[1]))["overlap"], sort_keys=True))' "$1/summary.json"; }

# ---- no warning -----------------------------------------------------------------------------
run_case stiff.yaml stiff --threads 1
expect_rc 0 "run stiff.yaml"
if grep -q "overlap by" stiff.err; then fail "stiff: warned: $(cat stiff.err)"; else ok; fi
"$PY" - stiff/summary.json <<'PY' || fail "stiff: summary.json overlap record"
import json, sys
s = json.load(open(sys.argv[1]))
o = s["overlap"]
assert o["warned"] is False and "first" not in o, o
assert 0 < o["max"] < 0.05 and o["max"] == max(o["max_particle"], o["max_wall"]), o
assert o["warning_threshold"] == 0.05, o
assert s["warning_messages"] == [] and s["warnings"] == 0, s["warning_messages"]
PY

# ---- warning ---------------------------------------------------------------------------------
run_case soft.yaml soft --threads 1
expect_rc 0 "run soft.yaml"
n=$(grep -c "overlap by" soft.err)
check "soft: one overlap warning line (got $n)" [ "$n" = 1 ]
contains soft.err "magsep: warning: step " "soft: the warning names the step"
contains soft.err "of the smaller radius (warning threshold 5%, numerics.overlap_warning)" "soft: threshold"
contains soft.err "Raise the materials' youngs_modulus (and lower numerics.dt with it" "soft: what to do"
contains soft.err "docs/models.md \"Overlap warning\"" "soft: where to read"
"$PY" - soft <<'PY' || fail "soft: summary.json overlap record"
import csv, json, math, re, sys
d = sys.argv[1]
s = json.load(open(d + "/summary.json"))
o = s["overlap"]
f = o["first"]
assert o["warned"] is True and f["overlap"] > 0.05, o
assert f["materials"] == ["glass", "glass"] and f["wall"] is None and f["ids"][0] < f["ids"][1], f
final = {int(r["id"]): r for r in csv.DictReader(open(d + "/particles_final.csv"))}
assert all(i in final for i in f["ids"]), (f["ids"], "not among the final particles")
line = [m for m in s["warning_messages"] if "overlap by" in m]
assert len(line) == 1 and s["warnings"] >= 1, s["warning_messages"]
want = "step %d (t = %.6g s): particles %d (glass) and %d (glass) overlap by %.1f%%" % (
    f["step"], f["time"], f["ids"][0], f["ids"][1], 100 * f["overlap"])
assert line[0].startswith(want), (line[0], want)
rows = list(csv.DictReader(open(d + "/timeseries.csv")))
before = [float(r["max_overlap"]) for r in rows if int(r["step"]) < f["step"]]
assert before and max(before) <= 0.05, max(before)
assert o["max"] >= f["overlap"] and o["max"] >= max(float(r["max_overlap"]) for r in rows), o
# the final state's largest particle overlap, computed here (O(N^2), minimum image along y)
L = 0.0015
P = [(float(r["x"]), float(r["y"]), float(r["z"]), float(r["radius"])) for r in final.values()]
worst = 0.0
for a in range(len(P)):
    for b in range(a + 1, len(P)):
        dx, dy, dz = P[b][0] - P[a][0], P[b][1] - P[a][1], P[b][2] - P[a][2]
        dy -= L * round(dy / L)
        ov = (P[a][3] + P[b][3] - math.sqrt(dx * dx + dy * dy + dz * dz)) / min(P[a][3], P[b][3])
        worst = max(worst, ov)
assert 0 < worst <= o["max_particle"] * (1 + 1e-6), (worst, o)
print("soft: first at step %d, %.4f; run max %.4f (particles %.4f, walls %.4f); final state %.4f"
      % (f["step"], f["overlap"], o["max"], o["max_particle"], o["max_wall"], worst))
PY

run_case soft.yaml soft2 --threads 2
expect_rc 0 "run soft.yaml --threads 2"
check "soft: 2 threads give the same overlap record" [ "$(overlap_json soft)" = "$(overlap_json soft2)" ]
n=$(grep -c "overlap by" soft2.err)
check "soft --threads 2: one warning line (got $n)" [ "$n" = 1 ]

# ---- a restart keeps the record -----------------------------------------------------------------
# soft.yaml cut at 2.5 ms (after the warning at about 2.2 ms; checkpoints every 1000 steps) and
# restarted to its end: the same record as the uninterrupted run, and no second warning line.
sed -e 's/^  end_time: .*/  end_time: 0.0025/' soft.yaml > soft-half.yaml
"$MAGSEP" run soft-half.yaml -o split --quiet --threads 1 >/dev/null 2>split.err
RC=$?
expect_rc 0 "run soft-half.yaml"
check "soft-half: warned before the checkpoint" grep -q '"warned": true' split/summary.json
"$MAGSEP" run soft.yaml --restart split --quiet --threads 1 >re.out 2>re.err
RC=$?
expect_rc 0 "restart soft.yaml"
check "restart: the final particles of the uninterrupted run" cmp -s soft/particles_final.csv split/particles_final.csv
check "restart: the uninterrupted run's overlap record" [ "$(overlap_json soft)" = "$(overlap_json split)" ]
if grep -q "overlap by" re.err; then fail "restart: warned again: $(cat re.err)"; else ok; fi

# ---- off, and a wall ---------------------------------------------------------------------------
sed -e '/^  end_time: /a\  overlap_warning: 0' soft.yaml > off.yaml
run_case off.yaml off --threads 1
expect_rc 0 "run off.yaml"
if grep -q "overlap by" off.err; then fail "off: warned: $(cat off.err)"; else ok; fi
check "off: warned false" grep -q '"warned": false' off/summary.json

sed -e '/^  end_time: /a\  overlap_warning: 0.03\n  particle_contacts: false' soft.yaml > wall.yaml
run_case wall.yaml wall --threads 1
expect_rc 0 "run wall.yaml"
contains wall.err "(glass) and wall '" "wall: the warning names the wall"
"$PY" - wall/summary.json <<'PY' || fail "wall: summary.json overlap record"
import json, sys
o = json.load(open(sys.argv[1]))["overlap"]
f = o["first"]
assert o["max_particle"] == 0 and f["wall"] in ("box", "wire") and f["materials"] == ["glass", "steel"], o
assert f["ids"][1] == -1 and f["overlap"] > 0.03 and o["warning_threshold"] == 0.03, f
PY

# ---- MPI: 1 and 2 ranks agree -------------------------------------------------------------------
MPIRUN=$(command -v mpirun || true)
if [ -n "$MPIRUN" ] && ldd "$MAGSEP" 2>/dev/null | grep -q libmpi; then  # (a build with MS_MPI)
    MPI=("$MPIRUN" --oversubscribe)
    [ "$(id -u)" -eq 0 ] && MPI+=(--allow-run-as-root)
    for np in 1 2; do
        OMP_NUM_THREADS=1 "${MPI[@]}" -np "$np" "$MAGSEP" run soft.yaml -o "mpi$np" --quiet >"mpi$np.out" 2>"mpi$np.err"
        RC=$?
        expect_rc 0 "mpirun -np $np run soft.yaml"
        n=$(grep -c "overlap by" "mpi$np.err")
        check "mpirun -np $np: one warning line, from rank 0 (got $n)" [ "$n" = 1 ]
    done
    check "mpirun: 1 and 2 ranks give the same overlap record" [ "$(overlap_json mpi1)" = "$(overlap_json mpi2)" ]
    check "mpirun: the record warned" grep -q '"warned": true' mpi2/summary.json
fi

finish
