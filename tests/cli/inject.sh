#!/bin/bash
# No code execution from data (docs/reliability.md): nothing that a case file, a run folder or a
# command-line argument holds reaches gnuplot as code in `magsep report` or `magsep sweep`.
# Every payload below runs `touch $P` if it is executed; the test fails when $P appears.
# Payloads: backticks (gnuplot runs them as shell commands outside single quotes), a quote that
# ends a naive single- or double-quoted gnuplot string, and newlines followed by whole gnuplot
# command lines (`!cmd` and system("cmd")). Paths:
#   1. a wall name in a case file (through a real run, its summary.json and buildup.csv);
#   2. a crafted run folder: summary.json (wire name, case name, null numbers) and buildup.csv
#      (the wire column, NaN and 1e308 in the numbers: UBSan's signed overflow, issue 17);
#   3. a newline in the run folder's name and in -o;
#   4. magsep sweep: the case file's name, -o and --set values (collected with --collect).
# Each report or sweep must still render (exit 0, PNGs written) or fail cleanly (exit 1 or 2 with
# a message), never crash, and never print a sanitizer's "runtime error" (under MS_SANITIZE).
. "$(dirname "$0")/lib.sh"
cd "$WORK" || exit 1
# The payloads touch $Q (expanded by the shell that would run them): no slash, so that they
# can be part of a file or folder name.
export Q="$WORK/pwned"
P=$Q
BT='`touch $Q`'
SQ="'.system('touch \$Q').'"
DQ='".system("touch $Q")."'
NL=$'\n!touch $Q\nsystem("touch $Q")\n'
EVIL="w${BT}${SQ}${DQ}x" # one line, no comma (a CSV cell), under the 63 bytes of a wall name

# not_run WHAT: the payload did not run (and resets for the next check).
not_run() {
    if [ -e "$P" ]; then fail "$1: a command from data was executed ($P exists)"; rm -f "$P"; else ok; fi
}
# clean WHAT FILE: no sanitizer report in FILE.
clean() {
    if grep -q "runtime error\|AddressSanitizer\|LeakSanitizer" "$2"; then fail "$1: sanitizer report:"; sed 's/^/    | /' "$2" >&2; else ok; fi
}
# rendered WHAT DIR [PAGE]: the page (default index.html) and its PNGs were written.
rendered() {
    check "$1: ${3:-index.html}" [ -s "$2/${3:-index.html}" ]
    local n
    n=$(find "$2" -name '*.png' -size +0 | wc -l)
    check "$1: PNGs written ($n)" [ "$n" -ge 4 ]
}

# ---- 1. a wall name with a payload, through a real run --------------------------------------
"$PY" - "$CASES/capture-small.yaml" "$EVIL" >evil-wall.yaml <<'PY'
import json, sys
t = open(sys.argv[1]).read()
q = json.dumps(sys.argv[2])  # a JSON string is a YAML double-quoted scalar
t = t.replace("name: wire,", "name: %s," % q).replace("wall: wire}", "wall: %s}" % q)
print(t.replace("  end_time: 3.0e-3", "  end_time: 1.0e-3"), end="")
PY
check "the wall was renamed" grep -qF "$BT" evil-wall.yaml
run_case evil-wall.yaml run --threads 1
expect_rc 0 "run evil-wall.yaml"
not_run "magsep run with a wall name holding backticks"
check "summary.json holds the wall name" grep -qF 'touch' run/summary.json
check "buildup.csv holds the wall name" grep -qF "$BT" run/buildup.csv
run_cli rep1 report run
expect_rc 0 "report of a run whose wall name holds backticks and quotes"
not_run "magsep report (wall name from the case file)"
clean "report (wall name)" rep1.err
rendered "report (wall name)" run/report
check "buildup.png drawn for that wire" [ -s run/report/buildup.png ]

# ---- 2. a crafted run folder --------------------------------------------------------------------
cp -r run crafted
rm -rf crafted/report
"$PY" - crafted/summary.json "$EVIL$NL" <<'PY'
import json, sys
p, evil = sys.argv[1], sys.argv[2]
s = json.load(open(p))
s["case"] = evil
s["source"] = evil
s["message"] = evil
s["simulated_time"] = None   # a non-finite number written as null
s["capture"]["efficiency"] = None
json.dump(s, open(p, "w"))
PY
# rows with NaN, 1e308, -1e308, inf and text in every number column (rows of the first wire in
# buildup.csv, some at its last snapshot with valid angles, so that the counts are summed;
# deposit.csv ids that doubled overflowed int64: UBSan's signed overflow, issue 17)
"$PY" - crafted "$BT" <<'PY'
import csv, sys
d, bt = sys.argv[1], sys.argv[2]
bad = ["nan", "1e308", "-1e308", "inf", "-inf", bt, ""]
def add(name, row_of):
    rows = list(csv.reader(open(f"{d}/{name}")))
    with open(f"{d}/{name}", "a", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        for v in bad:
            w.writerow(row_of(rows[0], rows[-1], v))
add("buildup.csv", lambda h, last, v: [v, v, last[2], v, v, v])
add("buildup.csv", lambda h, last, v: [last[0], last[1], last[2], "10", v, "2"])   # count
add("buildup.csv", lambda h, last, v: [last[0], last[1], last[2], "20", "1.5", v])  # r_b
add("aggregate_sizes.csv", lambda h, last, v: [v, v, v, v])
add("deposit.csv", lambda h, last, v: [v] + last[1:])                              # id
add("particles_final.csv", lambda h, last, v: [v if k != 1 else last[k] for k in range(len(h))])
PY
run_cli rep2 report crafted
expect_rc 0 "report of a crafted run folder"
not_run "magsep report (crafted summary.json and buildup.csv)"
clean "report (crafted folder)" rep2.err
rendered "report (crafted folder)" crafted/report
check "the crafted case name is escaped on the page" grep -qF '&quot;.system(&quot;touch' crafted/report/index.html
contains crafted/report/index.html "<th>simulated time</th><td>null" "a null number is shown as null"

# a wire name with a newline (summary.json only: it cannot be a CSV cell)
cp -r run crafted-nl
rm -rf crafted-nl/report
"$PY" - crafted-nl/summary.json "$EVIL$NL" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); s["capture"]["wires"][0]["name"] = sys.argv[2]; json.dump(s, open(sys.argv[1], "w"))
PY
run_cli rep3 report crafted-nl
expect_rc 0 "report with a newline in the wire name"
not_run "magsep report (newline in the wire name)"
clean "report (newline in the wire name)" rep3.err

# summary.json that is not JSON (bare inf of an old run), or a FIFO: exit 2 naming the file
cp -r run badjson
rm -rf badjson/report
sed -i 's/"kinetic_energy": [^,]*/"kinetic_energy": inf/' badjson/summary.json
run_cli rep4 report badjson
expect_rc 2 "report of a summary.json with a bare inf"
contains rep4.err "badjson/summary.json:" "the message names summary.json"
mkdir fifo && mkfifo fifo/summary.json
timeout 60 "$MAGSEP" report fifo >rep5.out 2>rep5.err # a reader that waits for a writer hangs
RC=$?
expect_rc 2 "report of a folder whose summary.json is a FIFO"
contains rep5.err "fifo/summary.json: is a pipe (FIFO), not a regular file" "FIFO refused by name"

# ---- 3. newlines in folder names and -o -------------------------------------------------------
D="dir$NL"
cp -r run "$D"
rm -rf "$D/report"
run_cli rep6 report "$D"
expect_rc 0 "report of a folder whose name holds newlines and gnuplot commands"
not_run "magsep report (newline in the folder name)"
rendered "report (newline in the folder name)" "$D/report"
O="$WORK/out$NL$BT"
run_cli rep7 report run -o "$O/page.html"
expect_rc 0 "report -o with newlines, backticks in the name"
not_run "magsep report -o (newline in the output name)"
rendered "report -o (newline in the name)" "$O" page.html

# ---- 4. magsep sweep: case file name, -o, --set values (one at a time) ----------------------------
CF="case$SQ$BT$NL.yaml"
cp "$SETTLE" "$CF"
cp "$SETTLE" plain.yaml
# sweep_collect WHAT CASE OUT VALUES: --collect over two crafted summaries, rendered, nothing run.
sweep_collect() {
    local what=$1 cf=$2 so=$3 vals=$4 i
    mkdir -p "$so/run_001" "$so/run_002"
    for i in 1 2; do
        printf '{"magsep_version": "0.1.0", "status": "completed", "message": "", "wall_time_s": 1,\n "capture": {"efficiency": 0.%d, "efficiency_resolved": null, "captured": 1, "inserted": 2, "escaped": 0}}\n' "$i" \
            >"$so/run_00$i/summary.json"
    done
    "$MAGSEP" sweep "$cf" --set "walls[0].name=$vals" -o "$so" --collect >sw.out 2>sw.err
    RC=$?
    expect_rc 0 "sweep --collect ($what)"
    not_run "magsep sweep ($what)"
    clean "sweep ($what)" sw.err
    check "sweep ($what): sweep.png is a PNG" [ "$(head -c 8 "$so/sweep.png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ]
    check "sweep ($what): a null efficiency_resolved is an empty cell" grep -q '^1,.*,completed,0.1,,1,2,0,' "$so/sweep.csv"
}
sweep_collect "payload in the case file name" "$CF" sw1 "a,b"
sweep_collect "payload in -o" plain.yaml "sweep$NL$DQ" "a,b"
sweep_collect "payload in the --set values" plain.yaml sw3 "a$BT$SQ,b$NL$DQ"

finish
