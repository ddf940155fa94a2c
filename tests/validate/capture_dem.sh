#!/usr/bin/env bash
# The full DEM code against the single-wire capture theory in its dilute limit
# (tests/data/cases/capture-dem.yaml: analytic saturated wire, potential flow, Stokes drag, no
# particle contacts, no magnetic interactions, no gravity; docs/validation.md).
# Particles are fed uniformly across |y| < Y = 3a at x = -8a; of those resolved (captured or gone
# through the outlet) a fraction p is captured, so Rc/a = p Y/a with the binomial standard error
# (Y/a) sqrt(p (1 - p)/N). The theory: `magsep validate capture` at the case's K and Vm/V0,
# trajectories from the same start line (--start 8) to touching spheres (--contact (a + b)/a).
# Passes when the two agree within 3 standard errors.
set -u
MAGSEP=${MAGSEP:?}
SRC=$(cd "$(dirname "$0")/../.." && pwd)
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
"$MAGSEP" run "$SRC/tests/data/cases/capture-dem.yaml" -o "$W/run" --quiet --threads "${MS_THREADS:-2}" || { echo "FAIL: the DEM run failed"; exit 1; }
# Vm/V0 and K of the case (the mapping of docs/models.md "Capture theory (single-wire HGMS)", as ms_capture_from_physical)
read -r K VM CONTACT < <(/usr/bin/python3 -c "
import math
mu0 = 4e-7 * math.pi; chi = 3e-3; ce = 3 * chi / (3 + chi); Ms = 1.35e6; H0 = 8e5
b = 1e-5; eta = 1e-3; a = 5e-4; U = 0.05
print(Ms / (2 * H0), 2 * mu0 * ce * Ms * H0 * b * b / (9 * eta * a) / U, (a + b) / a)")
TH=$("$MAGSEP" validate capture --config longitudinal --K "$K" --vm-v0 "$VM" --start 8 --contact "$CONTACT" --csv | tail -1 | cut -d, -f4)
/usr/bin/python3 - "$W/run/summary.json" "$TH" "$K" "$VM" <<'PY'
import json, math, sys
c = json.load(open(sys.argv[1]))["capture"]
th, K, vm = float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
n = c["captured"] + c["escaped"]
p = c["captured"] / n
Y = 3.0
rc, se = p * Y, Y * math.sqrt(p * (1 - p) / n)
print("config,K,vm_over_v0,Rc_over_a_theory,Rc_over_a_dem,standard_error,resolved,captured,inserted")
print(f"longitudinal,{K:.6g},{vm:.6g},{th:.6g},{rc:.6g},{se:.3g},{n},{c['captured']},{c['inserted']}")
dev = abs(rc - th) / se
print(f"# DEM - theory = {rc - th:+.4f} a = {dev:.2f} standard errors")
if n < 0.9 * c["inserted"]:
    print("FAIL: fewer than 90 % of the particles resolved by the end of the run"); sys.exit(1)
if dev > 3:
    print("FAIL: the DEM capture radius is more than 3 standard errors from the theory"); sys.exit(1)
print("ok")
PY
