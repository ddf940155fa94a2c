#!/usr/bin/python3
"""Sequences in p of the split models against the reference to contact, from the CSV files of

  magsep validate cluster --n N --chi X --samples 1 --gap 0 --seed K \\
      --model split-1-3b-rem,split-2-3b-rem,split-3-3b-rem[,...] --csv > FILE

(docs/validation.md, "Touching clusters: more clusters at chi = 10, the alternation, and the cost"). Per chi,
for every sphere with all three of split-1/2/3-3b-rem, e_p = F_p - F_exact, and prints:
- the distribution (median, 90th percentile, max, RMS) of the relative error
  |F - F_exact| / max(|F_exact|, 0.1 F_rms) (as validate cluster) of
  p = 1, 2, 3, the mean of p = 2 and 3 (split-23-3b-rem), the weighted mean
  (F_3 + q F_2)/(1 + q) for q = 0.85 (the chains' ratio |e_3|/|e_2|), and the Aitken step on
  p = 1, 2, 3 per component (x_3 - (x_3 - x_2)^2 / (x_3 - 2 x_2 + x_1), the mean of 2 and 3 where
  the denominator is below 1e-12 of the force scale);
- whether the sequence alternates: the share of spheres with e_2 . e_3 < 0, with e_1 . e_2 < 0,
  and the median of |e_3| / |e_2|;
- the factor by which an error of the reference relative to the cluster's largest force (its
  stopping test) enters a sphere's rel_err: largest |F_exact| / max(|F_exact|, 0.1 F_rms).
Standard library only:  /usr/bin/python3 tools/cluster-extrapolate.py out/c10/*.csv
"""
import csv
import math
import os
import sys


def quantile(v, q):
    t = q * (len(v) - 1)
    k = int(math.floor(t))
    return v[k] + (t - k) * (v[k + 1] - v[k]) if k + 1 < len(v) else v[-1]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def main(paths):
    if not paths:
        sys.exit("usage: cluster-extrapolate.py FILE.csv ...")
    spheres = {}  # (chi, file, sample, sphere) -> {"exact": F, model: F}
    floor = {}    # (file, sample, chi) -> 0.1 F_rms
    for p in paths:
        if os.path.getsize(p) == 0:
            continue
        rows = list(csv.DictReader(open(p)))
        if rows and "near_field" not in rows[0]:
            sys.exit("%s: no near_field column (run validate cluster with several models)" % p)
        for r in rows:
            chi = float(r["chi"])
            key = (chi, p, r["sample"], r["sphere"])
            s = spheres.setdefault(key, {})
            s["exact"] = [float(r["F%s_exact" % c]) for c in "xyz"]
            s[r["near_field"]] = [float(r["F%s_model" % c]) for c in "xyz"]
    by = {}
    for key, s in spheres.items():
        by.setdefault((key[0], key[1], key[2]), []).append(s)
    for k, ss in by.items():
        floor[k] = 0.1 * math.sqrt(sum(dot(s["exact"], s["exact"]) for s in ss) / len(ss))
    names = ["split-1-3b-rem", "split-2-3b-rem", "split-3-3b-rem"]
    for chi in sorted({k[0] for k in spheres}):
        errs = {}
        alt12 = alt23 = cnt = 0
        ratios = []
        amp = []
        clusters = set()
        for key, s in spheres.items():
            if key[0] != chi or any(m not in s for m in names):
                continue
            clusters.add((key[1], key[2]))
            cnt += 1
            fe = s["exact"]
            f1, f2, f3 = (s[m] for m in names)
            den = max(math.sqrt(dot(fe, fe)), floor[(key[0], key[1], key[2])])
            fmax = max(math.sqrt(dot(t["exact"], t["exact"])) for t in by[(key[0], key[1], key[2])])
            amp.append(fmax / den)
            e = [[f[c] - fe[c] for c in range(3)] for f in (f1, f2, f3)]
            alt12 += dot(e[0], e[1]) < 0
            alt23 += dot(e[1], e[2]) < 0
            n2 = math.sqrt(dot(e[1], e[1]))
            if n2 > 0:
                ratios.append(math.sqrt(dot(e[2], e[2])) / n2)
            q = 0.85
            ait = []
            for c in range(3):
                d2 = f3[c] - 2 * f2[c] + f1[c]
                if abs(d2) < 1e-12 * den:
                    ait.append(0.5 * (f2[c] + f3[c]))
                else:
                    ait.append(f3[c] - (f3[c] - f2[c]) ** 2 / d2)
            cand = {
                "p = 1": f1, "p = 2": f2, "p = 3": f3,
                "mean of 2, 3": [0.5 * (f2[c] + f3[c]) for c in range(3)],
                "weighted, q = 0.85": [(f3[c] + q * f2[c]) / (1 + q) for c in range(3)],
                "Aitken 1, 2, 3": ait,
            }
            for name, f in cand.items():
                d = [f[c] - fe[c] for c in range(3)]
                errs.setdefault(name, []).append(math.sqrt(dot(d, d)) / den)
        if not cnt:
            continue
        amp.sort()
        print("chi %g: %d clusters, %d spheres; e_2.e_3 < 0 for %.0f %%, e_1.e_2 < 0 for %.0f %%, median |e_3|/|e_2| %.2f"
              % (chi, len(clusters), cnt, 100.0 * alt23 / cnt, 100.0 * alt12 / cnt, quantile(sorted(ratios), 0.5)))
        print("  largest force / the sphere's denominator (what a reference error relative to the largest force "
              "becomes in rel_err): median %.1f, 90th percentile %.1f, max %.1f" % (
                  quantile(amp, 0.5), quantile(amp, 0.9), amp[-1]))
        print("| chi | sequence | median | 90th percentile | max | RMS |")
        print("|---|---|---|---|---|---|")
        for name, v in errs.items():
            v.sort()
            rms = math.sqrt(sum(x * x for x in v) / len(v))
            print("| %g | %s | %.1f %% | %.1f %% | %.1f %% | %.1f %% |" % (
                chi, name, 100 * quantile(v, 0.5), 100 * quantile(v, 0.9), 100 * v[-1], 100 * rms))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
