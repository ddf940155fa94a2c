#!/usr/bin/env bash
# Byte-identity check for refactorings that must not change results (issue: one kernel per physics).
#
#   tools/check-identical.sh [REV] [--quick]
#
# Builds REV (default: HEAD) in a temporary worktree and the current working tree, runs the same
# short cases with both binaries (the default case and the examples cut short, the small test cases,
# 1, 2 and 3 threads, 2 MPI ranks where MPI is built, and the state digests of the benchmarks), and
# compares every output file byte for byte. summary.json is compared with its timing fields removed
# (wall times differ from run to run). Exit 0 when everything is identical, 1 otherwise.
set -euo pipefail
top=$(git rev-parse --show-toplevel)
cd "$top"
rev=HEAD
quick=0
for a in "$@"; do
  case "$a" in
    --quick) quick=1 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) rev=$a ;;
  esac
done
work=$(mktemp -d "${TMPDIR:-/tmp}/magsep-ident.XXXXXX")
[ -n "${KEEP:-}" ] || trap 'git -C "$top" worktree remove --force "$work/base-src" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
jobs=$(nproc 2>/dev/null || echo 2)

echo "check-identical: baseline $rev ($(git rev-parse --short "$rev")) against the working tree"
git worktree add --detach "$work/base-src" "$rev" >/dev/null 2>&1
build() { # SRC BUILD
  cmake -S "$1" -B "$2" -DCMAKE_BUILD_TYPE=Release -DMS_TESTS=OFF >/dev/null
  cmake --build "$2" -j "$jobs" --target magsep_cli >/dev/null
}
build "$work/base-src" "$work/base-build"
build "$top" "$work/new-build"
base_bin=$work/base-build/magsep
new_bin=$work/new-build/magsep

# Cases, cut short: NAME FILE END_TIME (the file's end_time is replaced; output.interval kept).
mkdir -p "$work/cases"
"$new_bin" run --print-default > "$work/cases/default-full.yaml"
cases=("default $work/cases/default-full.yaml 0.002")
for f in examples/*.yaml; do cases+=("$(basename "$f" .yaml) $f 4e-4"); done
for f in tests/data/cases/{settle-small,chains-small,hgms-small,mpi-mixed,capture-small}.yaml; do
  [ -f "$f" ] && cases+=("$(basename "$f" .yaml) $f 0")
done
[ "$quick" = 1 ] && cases=("${cases[@]:0:3}")

cut_case() { # IN OUT END_TIME ; rewrites end_time (0: keep), snapshots every 1/4 of the run
  if [ "$3" = 0 ]; then cp "$1" "$2"; return; fi
  sed -E "s/^(\s*end_time:\s*)[-+0-9.eE]+/\1$3/; s/^(\s*interval:\s*)[-+0-9.eE]+/\1$(awk "BEGIN{print $3/4}")/" "$1" > "$2"
}

strip_summary() { # FILE -> stdout, without timing fields
  /usr/bin/python3 - "$1" <<'EOF'
import json, sys, re
def clean(o):
    if isinstance(o, dict):
        return {k: clean(v) for k, v in o.items()
                if not re.search(r'(time|seconds|_s$|wall|rss|memory|per_s|eta|date|host|version|threads_used)', k)
                or k in ('end_time', 'time', 'dt', 'sim_time')}
    if isinstance(o, list):
        return [clean(v) for v in o]
    return o
txt = open(sys.argv[1]).read()
try:
    print(json.dumps(clean(json.loads(txt)), sort_keys=True, indent=1))
except ValueError:
    print(txt)
EOF
}

fail=0
compare_dirs() { # A B LABEL
  local a=$1 b=$2 label=$3 f rel
  local la lb
  la=$(cd "$a" && find . -type f ! -name '*.log' | sort)
  lb=$(cd "$b" && find . -type f ! -name '*.log' | sort)
  if [ "$la" != "$lb" ]; then
    echo "  DIFF $label: different file lists"; diff <(echo "$la") <(echo "$lb") | head -10; fail=1; return
  fi
  local n=0 bad=0
  while read -r rel; do
    n=$((n + 1))
    case "$rel" in
      */summary.json|*/sweep.json)
        if ! cmp -s <(strip_summary "$a/$rel") <(strip_summary "$b/$rel"); then
          echo "  DIFF $label: $rel (beyond timing fields)"
          diff <(strip_summary "$a/$rel") <(strip_summary "$b/$rel") | head -8
          bad=1
        fi ;;
      */report/*) ;; # plots carry no new information beyond the CSVs
      *) if ! cmp -s "$a/$rel" "$b/$rel"; then echo "  DIFF $label: $rel"; bad=1; fi ;;
    esac
  done <<< "$la"
  if [ "$bad" = 0 ]; then echo "  same $label ($n files)"; else fail=1; fi
}

for c in "${cases[@]}"; do
  read -r name file endt <<< "$c"
  cut_case "$file" "$work/cases/$name.yaml" "$endt"
  # Relative paths in the case (field maps) resolve against the case's folder: run from there.
  cp "$work/cases/$name.yaml" "$(dirname "$file")/.ident-$name.yaml" 2>/dev/null || true
  cf="$(dirname "$file")/.ident-$name.yaml"
  mkdir -p "$work/out/base" "$work/out/new"
  for t in 1 2 3; do
    [ "$quick" = 1 ] && [ "$t" = 3 ] && continue
    for side in base new; do
      bin=$base_bin; [ "$side" = new ] && bin=$new_bin
      rc=0
      "$bin" run "$cf" -o "$work/out/$side/$name-t$t" --threads "$t" --quiet \
        > "$work/out-$side-$name-$t.log" 2>&1 || rc=$?
      echo "$rc" > "$work/rc-$side-$name-$t"
    done
    if ! cmp -s "$work/rc-base-$name-$t" "$work/rc-new-$name-$t"; then
      echo "  DIFF $name t=$t: exit status $(cat "$work/rc-base-$name-$t") vs $(cat "$work/rc-new-$name-$t")"; fail=1
    fi
    compare_dirs "$work/out/base/$name-t$t" "$work/out/new/$name-t$t" "$name threads=$t"
  done
  if [ "$quick" = 0 ] && command -v mpirun >/dev/null && [ "$name" = mpi-mixed ]; then
    for side in base new; do
      bin=$base_bin; [ "$side" = new ] && bin=$new_bin
      mpirun --allow-run-as-root --oversubscribe -np 2 "$bin" run "$cf" \
        -o "$work/out/$side/$name-mpi2" --threads 1 --quiet > "$work/mpi-$side.log" 2>&1 || true
    done
    compare_dirs "$work/out/base/$name-mpi2" "$work/out/new/$name-mpi2" "$name mpirun -np 2"
  fi
  rm -f "$cf"
done

# Benchmarks: the state digest that each bench prints (digest=...), when the baseline has one.
bench_digest() { "$1" bench "${@:2}" 2>/dev/null | tr ' ' '\n' | grep -E '^(digest|checksum)=' || true; }
for b in "dem-settle --n 3000 --steps 200 --settle 200 --threads 2" \
         "dipole --n 4000 --steps 5 --repeats 1 --threads 2"; do
  # shellcheck disable=SC2086
  db=$(bench_digest "$base_bin" $b); dn=$(bench_digest "$new_bin" $b)
  if [ -z "$db" ]; then echo "  (bench ${b%% *}: the baseline prints no digest)"
  elif [ "$db" = "$dn" ]; then echo "  same bench ${b%% *} ($db)"
  else echo "  DIFF bench ${b%% *}: $db vs $dn"; fail=1; fi
done

if [ "$fail" = 0 ]; then echo "check-identical: IDENTICAL"; else echo "check-identical: DIFFERENT"; fi
exit "$fail"
