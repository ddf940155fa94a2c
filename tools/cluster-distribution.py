#!/usr/bin/python3
"""Distribution of the per-sphere relative force error of the DEM near-field models against the
exact N-sphere multipole solution, from the CSV files of

  magsep validate cluster --n 10 --chi X --samples S --gap G --seed K \\
      --near-field none,pair,pair-hybrid [--model multi-4-mom2,...] --csv > FILE

(one file per seed and chi, so that a long study can stop at any time and keep what it has;
docs/validation.md, "Near-field correction: random clusters"). Prints a markdown table per chi
and model: clusters, spheres, median, 90th percentile (linear interpolation, as validate cluster),
max and RMS of rel_err = |F_model - F_exact| / max(|F_exact|, 0.1 F_rms) (study models of --model
after the DEM rows; empty files, from a run stopped early, are skipped). Standard library only.

  /usr/bin/python3 tools/cluster-distribution.py out/cluster/*.csv
"""
import csv
import math
import os
import sys


def quantile(v, q):
    t = q * (len(v) - 1)
    k = int(math.floor(t))
    return v[k] + (t - k) * (v[k + 1] - v[k]) if k + 1 < len(v) else v[-1]


def main(paths):
    if not paths:
        sys.exit("usage: cluster-distribution.py FILE.csv ...")
    err, clusters = {}, {}
    for p in paths:
        if os.path.getsize(p) == 0:
            continue
        for r in csv.DictReader(open(p)):
            if "near_field" not in r:
                sys.exit("%s: no near_field column (run validate cluster with --near-field)" % p)
            key = (float(r["chi"]), r["near_field"])
            err.setdefault(key, []).append(float(r["rel_err"]))
            clusters.setdefault(key, set()).add((p, r["sample"]))
    order = {"none": 0, "pair": 1, "pair-hybrid": 2, "multi-2-mom2": 3, "multi-3-mom2": 4, "multi-4-mom2": 5}
    print("| chi | near_field | clusters | spheres | median | 90th percentile | max | RMS |")
    print("|---|---|---|---|---|---|---|---|")
    for key in sorted(err, key=lambda k: (k[0], order.get(k[1], 9))):
        e = sorted(err[key])
        rms = math.sqrt(sum(x * x for x in e) / len(e))
        print("| %g | %s | %d | %d | %.1f %% | %.1f %% | %.1f %% | %.1f %% |" % (
            key[0], key[1], len(clusters[key]), len(e), 100 * quantile(e, 0.5), 100 * quantile(e, 0.9), 100 * e[-1],
            100 * rms))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
