#!/bin/bash
# Every broken case file of tests/data/bad_cases/ is rejected as a user would see it:
#   magsep check FILE      -> exit 2, stderr holds the line announced by the file's first line
#                             "# expect: FILE:LINE:COL: ...", and only that one (one fault, one
#                             message), nothing on stdout
#   magsep run FILE -o DIR -> exit 2, the same message, and DIR is not created
# run from the cases folder so that FILE is just the basename. Plus two files that cannot be
# kept there: one that does not exist and one of zero bytes.
# Usage: bad_cases.sh [SHARD NSHARDS]: shard SHARD (0 .. NSHARDS-1) checks the case files whose
# index in the sorted list is SHARD modulo NSHARDS; shard 0 also the valid base, the count and the
# special files (tests/cli.cmake registers the shards as cli_bad_cases_0 .. _3, so that ctest -j
# runs them side by side). No arguments: everything in one run.
SHARD=${1:-0}
NSHARDS=${2:-1}
CLI_TEST_NAME=bad_cases${2:+_$SHARD}
. "$(dirname "$0")/lib.sh"

# check_one DIR FILE EXPECTED
check_one() {
    local dir=$1 f=$2 expect=$3 name
    name=$(basename "$f" .yaml)
    (cd "$dir" && "$MAGSEP" check "$f" >"$WORK/$name.check.out" 2>"$WORK/$name.check.err")
    RC=$?
    expect_rc 2 "check $f"
    contains "$WORK/$name.check.err" "$expect" "check $f"
    if [ -s "$WORK/$name.check.out" ]; then fail "check $f: printed on stdout: $(head -c 200 "$WORK/$name.check.out")"; else ok; fi

    local out="$WORK/out-$name"
    (cd "$dir" && "$MAGSEP" run "$f" -o "$out" --threads 1 >"$WORK/$name.run.out" 2>"$WORK/$name.run.err")
    RC=$?
    expect_rc 2 "run $f"
    contains "$WORK/$name.run.err" "$expect" "run $f"
    if [ -e "$out" ]; then fail "run $f: created the output folder $out"; else ok; fi
}

if [ "$SHARD" -eq 0 ]; then
    # The valid case that the broken ones are variants of.
    (cd "$CASES" && "$MAGSEP" check bad-case-base.yaml >"$WORK/base.out" 2>"$WORK/base.err")
    RC=$?
    expect_rc 0 "check bad-case-base.yaml (the valid base of the bad cases)"
    contains "$WORK/base.out" "bad-case-base.yaml: ok" "check bad-case-base.yaml"
    all=("$BAD_CASES"/*.yaml)
    if [ "${#all[@]}" -ge 25 ]; then ok; else fail "only ${#all[@]} bad cases in $BAD_CASES (want >= 25)"; fi
fi

n=0
idx=-1
for path in "$BAD_CASES"/*.yaml; do
    idx=$((idx + 1))
    [ $((idx % NSHARDS)) -eq "$SHARD" ] || continue
    f=$(basename "$path")
    first=$(head -n 1 "$path")
    case "$first" in
        "# expect: "*) expect=${first#"# expect: "} ;;
        *) fail "$f: the first line must be '# expect: <message>'"; continue ;;
    esac
    case "$expect" in
        "$f:"[0-9]*:[0-9]*": "*) ok ;;
        *) fail "$f: the expected message must start with '$f:LINE:COL: '" ;;
    esac
    check_one "$BAD_CASES" "$f" "$expect"
    # each file has one fault: one message, not a second one built from the bad value
    lines=$(wc -l <"$WORK/$(basename "$f" .yaml).check.err")
    if [ "$lines" -eq 1 ]; then ok; else fail "check $f: $lines messages for one fault:"; sed 's/^/    | /' "$WORK/$(basename "$f" .yaml).check.err" >&2; fi
    n=$((n + 1))
done
if [ "$n" -ge 1 ]; then ok; else fail "shard $SHARD of $NSHARDS: no bad case files"; fi
if [ "$SHARD" -ne 0 ]; then
    echo "$n bad case files checked (shard $SHARD of $NSHARDS)"
    finish
fi

# A file that does not exist.
check_one "$WORK" does_not_exist.yaml "magsep: error: does_not_exist.yaml: cannot open: No such file or directory"
# A file of zero bytes: every required top-level key is reported missing.
: >"$WORK/zero_bytes.yaml"
check_one "$WORK" zero_bytes.yaml "zero_bytes.yaml:1:1: the case file is empty"
# Special files (docs/reliability.md, "Refused input"): read until memory ran out before.
check_one / dev/zero "magsep: error: dev/zero: is a character device (like /dev/zero), not a regular file"
mkfifo "$WORK/a_fifo.yaml"
check_one "$WORK" a_fifo.yaml "magsep: error: a_fifo.yaml: is a pipe (FIFO), not a regular file"
# Lists nested 100 000 deep (32 s in the parser before the limit of 64 levels).
{ printf 'x: '; head -c 100000 /dev/zero | tr '\0' '['; head -c 100000 /dev/zero | tr '\0' ']'; echo; } >"$WORK/deep.yaml"
check_one "$WORK" deep.yaml "deep.yaml:1:67: lists and mappings nested more than 64 deep (allowed: at most 64 levels)"
# A folder given as the case file.
mkdir -p "$WORK/a_folder.yaml"
(cd "$WORK" && "$MAGSEP" check a_folder.yaml >/dev/null 2>"$WORK/folder.err")
RC=$?
expect_rc 2 "check a_folder.yaml (a directory)"
contains "$WORK/folder.err" "a_folder.yaml: is a folder, not a file" "check a_folder.yaml (a directory)"

echo "$n bad case files checked (shard $SHARD of $NSHARDS)"
finish
