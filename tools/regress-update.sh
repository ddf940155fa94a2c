#!/bin/bash
# Regenerate the reference values of the regression tier (tests/regress/NAME.json) from the
# current build, on purpose: after a change that is meant to change results. The tolerances and
# their reasons are kept; only "value" is rewritten. Say in the commit why the results changed.
#   tools/regress-update.sh [--build DIR] [--probe] [NAME ...]    (default: every tests/regress/*.json)
#   --probe  also rerun each case with every density and Young's modulus x (1 + 1e-12), and with dt x (1 + 1e-12), and print how far each quantity moves: the
#            round-off sensitivity that the tolerances must cover (tests/regress/README.md); a case with magnetic interactions
#            also with magnetic.tol 1e-12 (what the dipole solver's tolerance itself moves)
set -eu
top=$(cd "$(dirname "$0")/.." && pwd)
build=$top/build
probe=0
names=()
while [ $# -gt 0 ]; do
  case $1 in
    --build) build=$2; shift 2 ;;
    --probe) probe=1; shift ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) names+=("$1"); shift ;;
  esac
done
[ ${#names[@]} -gt 0 ] || for f in "$top"/tests/regress/*.json; do names+=("$(basename "$f" .json)"); done
magsep=$build/magsep
[ -x "$magsep" ] || { echo "regress-update: no $magsep (build first, or give --build DIR)" >&2; exit 2; }
work=$(mktemp -d "${TMPDIR:-/tmp}/magsep-regress.XXXXXX")
trap 'rm -rf "$work"' EXIT
for n in "${names[@]}"; do
  echo "== $n"
  /usr/bin/python3 "$top/tests/regress/regress.py" update "$n" --magsep "$magsep" --work "$work"
  [ "$probe" = 1 ] && /usr/bin/python3 "$top/tests/regress/regress.py" probe "$n" --magsep "$magsep" --work "$work"
done
echo "regress-update: rewrote ${names[*]}; review with git diff tests/regress"
