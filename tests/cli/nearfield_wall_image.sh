#!/usr/bin/env bash
# magsep validate wall-image: the CSV format the docs promise; the model column (magsep's image
# term through the DEM code path) against the closed form of a point dipole with its point image,
# solved self-consistently here; far from the plane the model against the exact multipole
# solution; and the exact column (sphere + plane images) against an independent code path: for
# beta = 1 and a normal field it must be validate two-sphere's parallel F_exact at L = 2h.
# (and the model its cyclic pair force, the same physics through the pair code path).
. "$(dirname "$0")/lib.sh"
cd "$WORK"

run_cli inf validate wall-image --chi 3 --csv
expect_rc 0 "validate wall-image --chi 3 --csv"
check "validate wall-image: CSV header" test "$(head -1 inf.out)" = "chi,mu_wall,h_over_a,field,F_exact,F_model"
check "validate wall-image: 16 rows" test "$(tail -n +2 inf.out | wc -l)" -eq 16
run_cli fin validate wall-image --chi 10 --mu-wall 50 --csv
expect_rc 0 "validate wall-image --chi 10 --mu-wall 50"
run_cli low validate wall-image --chi 1 --mu-wall 2.5 --csv
expect_rc 0 "validate wall-image --chi 1 --mu-wall 2.5"

# Point dipole m = 4 pi a^3 A H0 at distance h from the plane, image factor beta: the image of the
# normal part m_n is beta m_n, of the tangential part -beta m_t, at distance 2h, so the image field
# at the sphere is 2 beta m_n / (4 pi (2h)^3) (normal) and + beta m_t / (4 pi (2h)^3) (tangential):
#   A = K / (1 - c beta K (a/2h)^3),  K = chi/(chi + 3),  c = 2 normal, 1 tangential;
# the force between the dipole and its image (towards the plane), mu_f = H0 = a = 1:
#   F = 3 mu_f m^2 beta c' / (4 pi (2h)^4) = c' pi beta A^2 / (4 h^4),  c' = 2 (normal), 1 (tangential) x 3.
"$PY" - inf.out fin.out low.out > cf.txt 2>&1 <<'PY'
import csv, math, sys
worst = 0.0
n = 0
for path in sys.argv[1:]:
    for r in csv.DictReader(open(path)):
        chi, mu, h = float(r["chi"]), float(r["mu_wall"]), float(r["h_over_a"])
        beta = 1.0 if math.isinf(mu) else (mu - 1) / (mu + 1)
        K = chi / (chi + 3)
        c = 2.0 if r["field"] == "normal" else 1.0
        A = K / (1 - c * beta * K / (2 * h) ** 3)
        F = 3 * c * math.pi * beta * A * A / (4 * h ** 4)
        worst = max(worst, abs(float(r["F_model"]) / F - 1))
        n += 1
print(n, worst)
sys.exit(0 if n == 48 and worst < 1e-10 else 1)
PY
rc=$?
check "model = self-consistent point-dipole image force at every h ($(cat cf.txt))" test $rc -eq 0

"$PY" - inf.out fin.out low.out > far.txt 2>&1 <<'PY'
import csv, sys
# far from the plane both are the dipole image: at h = 3a within 1e-3 (chi <= 3, beta = 1), and
# the error shrinks monotonically with h
for path in sys.argv[1:]:
    rows = list(csv.DictReader(open(path)))
    for field in ("normal", "tangential"):
        e = [abs(float(r["F_model"]) / float(r["F_exact"]) - 1) for r in rows if r["field"] == field]
        assert all(e[i] >= e[i + 1] for i in range(len(e) - 1)), (path, field, e)
        if float(rows[0]["chi"]) <= 3:
            assert e[-1] < 1e-3, (path, field, e[-1])
print("ok")
PY
check "far from the plane the model equals the exact solution ($(cat far.txt))" grep -q ok far.txt

run_cli pair validate two-sphere --chi 3 --csv
expect_rc 0 "validate two-sphere --chi 3"
"$PY" - inf.out pair.out > mirror.txt 2>&1 <<'PY'
import csv, sys
pair = {float(r["L_over_d"]): r for r in csv.DictReader(open(sys.argv[2])) if r["field"] == "parallel"}
worst_ex = worst_mod = 0.0
n = 0
for r in csv.DictReader(open(sys.argv[1])):
    h = float(r["h_over_a"])
    if r["field"] != "normal" or h not in pair:
        continue
    p = pair[h]  # L = 2h, i.e. L/d = h/a
    worst_ex = max(worst_ex, abs(float(r["F_exact"]) / float(p["F_exact"]) - 1))
    worst_mod = max(worst_mod, abs(float(r["F_model"]) / float(p["F_cyclic"]) - 1))
    n += 1
print(n, worst_ex, worst_mod)
sys.exit(0 if n == 7 and worst_ex < 1e-5 and worst_mod < 2e-9 else 1)  # two-sphere prints 10 digits
PY
rc=$?
check "beta = 1, normal field: half of the two-sphere problem at L = 2h ($(cat mirror.txt))" test $rc -eq 0

run_cli badmu validate wall-image --mu-wall -3
expect_rc 2 "validate wall-image --mu-wall -3"
contains badmu.err "magsep validate wall-image: option --mu-wall: bad value '-3' (allowed: a relative permeability mu_w/mu_f > 0, or inf)" "validate wall-image --mu-wall -3 message"
finish
