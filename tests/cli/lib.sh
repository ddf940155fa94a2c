# Shared helpers of the end-to-end CLI tests (sourced by tests/cli/*.sh; see tests/cli.cmake).
# Environment (set by CTest): MAGSEP (the built CLI), MS_SOURCE_DIR, MS_BINARY_DIR.
# Each test works in its own fresh folder $WORK under $MS_BINARY_DIR/cli-work/, which is removed
# when the test passes and kept (for a look) when it fails.
set -u

: "${MAGSEP:?MAGSEP must name the magsep binary}"
: "${MS_SOURCE_DIR:?MS_SOURCE_DIR must be set}"
: "${MS_BINARY_DIR:?MS_BINARY_DIR must be set}"

# OpenMP threads that wait passively. libgomp's default busy-waiting makes a 2-thread run of the
# small case about 100x slower when another process competes for the cores (measured on 2 cores
# with `magsep bench dem-settle` running beside it: 49.6 s instead of 0.5 s; passive: 2.5 s).
# The wait policy does not change any result. A policy set by the caller is kept.
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"

# The independent VTK reader must run on the system interpreter (stdlib only).
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
VTK_READ="$MS_SOURCE_DIR/tests/tools/vtk_read.py"
CASES="$MS_SOURCE_DIR/tests/data/cases"
BAD_CASES="$MS_SOURCE_DIR/tests/data/bad_cases"
SETTLE="$CASES/settle-small.yaml"

# A script run in shards (tests/cli.cmake) names each shard CLI_TEST_NAME, for a work folder of its own.
TEST_NAME=${CLI_TEST_NAME:-$(basename "$0" .sh)}
WORK="$MS_BINARY_DIR/cli-work/$TEST_NAME"
rm -rf "$WORK"
mkdir -p "$WORK"
FAILS=0
CHECKS=0

fail() { echo "FAIL: $*" >&2; FAILS=$((FAILS + 1)); }
ok() { CHECKS=$((CHECKS + 1)); }
# check COND-DESCRIPTION then a command: counts a check, reports a failure.
check() { local what=$1; shift; if "$@"; then ok; else fail "$what"; fi; }

# run_cli OUTPREFIX ARGS...: runs magsep, stdout -> OUTPREFIX.out, stderr -> OUTPREFIX.err,
# exit status -> $RC.
run_cli() {
    local pre=$1; shift
    "$MAGSEP" "$@" >"$pre.out" 2>"$pre.err"
    RC=$?
}

# expect_rc WANT WHAT: compares $RC.
expect_rc() {
    if [ "$RC" -eq "$1" ]; then ok; else fail "$2: exit status $RC, expected $1"; fi
}

# contains FILE SUBSTRING WHAT: fixed-string search.
contains() {
    if grep -qF -- "$2" "$1"; then ok; else fail "$3: '$2' not found in $(basename "$1"):"; sed 's/^/    | /' "$1" >&2; fi
}

# json_get FILE KEY: the value of a top-level key of a JSON object (Python's json module).
json_get() {
    "$PY" -c 'import json,sys; v=json.load(open(sys.argv[1]))[sys.argv[2]]; print(v if not isinstance(v,(dict,list)) else json.dumps(v))' "$1" "$2"
}

# Run the settle-small case (or another CASE) with the given extra arguments into DIR.
run_case() {
    local case=$1 dir=$2; shift 2
    "$MAGSEP" run "$case" -o "$dir" --quiet "$@" >"$dir.out" 2>"$dir.err"
    RC=$?
}

# restart_check CASE EVERY HALF WHAT: in the current folder, CASE with checkpoints every EVERY steps
# (stats every 1e-5 s) run to its end (ckfull/) and to end_time HALF then on with --restart
# (cksplit/): the restart exits 0 and the final particles are identical byte for byte.
restart_check() {
    local case=$1 every=$2 half=$3 what=$4
    sed "s/^  stats_interval: .*/  stats_interval: 1.0e-5\n  checkpoint_every: $every/" "$case" > ck.yaml
    sed "s/^  end_time: .*/  end_time: $half/" ck.yaml > ck-half.yaml
    "$MAGSEP" run ck.yaml -o ckfull --quiet --threads 1 >/dev/null 2>&1
    "$MAGSEP" run ck-half.yaml -o cksplit --quiet --threads 1 >/dev/null 2>&1
    "$MAGSEP" run ck.yaml --restart cksplit --quiet --threads 1 >ckre.out 2>ckre.err
    RC=$?
    expect_rc 0 "restart with $what"
    check "$what restart: final particles identical" cmp -s ckfull/particles_final.csv cksplit/particles_final.csv
}

# vtk_compare A.vtp B.vtp RELTOL: the points and every point-data array of two snapshots agree
# (same names, types and tuple counts; each value within RELTOL relative, with a floor of RELTOL
# times the array's largest magnitude for entries near zero). Prints "bitwise" or "within".
# Decoding goes through tests/tools/vtk_read.py (which also validates both files).
vtk_compare() {
    "$PY" - "$VTK_READ" "$1" "$2" "$3" <<'PYEOF'
import importlib.util, sys
spec = importlib.util.spec_from_file_location("vtk_read", sys.argv[1])
V = importlib.util.module_from_spec(spec)
spec.loader.exec_module(V)
captured = []
orig = V.summarize
def grab(elem, app, endian, n, where):
    s, values = orig(elem, app, endian, n, where)
    captured.append((where, s["name"], s["type"], s["ncomp"], values))
    return s, values
V.summarize = grab
def arrays(path):
    del captured[:]
    V.read_dataset(path)
    return list(captured)
a, b = arrays(sys.argv[2]), arrays(sys.argv[3])
tol = float(sys.argv[4])
sig = lambda arrs: [(w, n, t, c, len(v)) for w, n, t, c, v in arrs]
if sig(a) != sig(b):
    sys.exit("arrays differ in layout:\n  %s\n  %s" % (sig(a), sig(b)))
bitwise = True
worst = (0.0, "")
for (w, n, t, c, va), (_, _, _, _, vb) in zip(a, b):
    if va == vb:
        continue
    bitwise = False
    floor = tol * max([abs(x) for x in va] + [abs(x) for x in vb] + [0.0])
    for i, (x, y) in enumerate(zip(va, vb)):
        lim = max(tol * max(abs(x), abs(y)), floor)
        d = abs(x - y)
        if d > lim:
            sys.exit("%s array %r value %d: %r vs %r (|diff| %.3g > %.3g)" % (w, n, i, x, y, d, lim))
        r = d / max(abs(x), abs(y), 1e-300)
        if r > worst[0]:
            worst = (r, "%s[%d]" % (n, i))
print("bitwise" if bitwise else "within (largest relative difference %.3g at %s)" % worst)
PYEOF
}

finish() {
    if [ "$FAILS" -ne 0 ]; then
        echo "$TEST_NAME: $FAILS of $((CHECKS + FAILS)) checks FAILED (work folder kept: $WORK)" >&2
        exit 1
    fi
    echo "$TEST_NAME: all $CHECKS checks passed"
    rm -rf "$WORK"
    exit 0
}
