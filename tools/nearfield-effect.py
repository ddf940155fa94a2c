#!/usr/bin/python3
"""Effect of the near-field correction (magnetic.near_field) and of the wire's magnetic image
(magnetic.wall_image) on the built-in default case cut short (docs/validation.md, "Near-field
correction and wall image: effect on the default case").

Runs `magsep run --print-default` with end_time --end-time for every variant
  none, pair, pair-hybrid                       (no image)
  none+image, pair+image                        (the wire's image, image_permeability 1000 =
                                                 the FEM's mu_r of the steel: a linear wire)
and --seeds extra seeds of none and pair (the scatter of one run), and tabulates capture
efficiency, the deposit's solid fraction phi, r_b/a at theta = 0 and its upstream mean (the
metrics of tools/modulus-study.py), and the aggregates of the last time-series row (mean size of
the aggregates, largest component, particles in aggregates). Standard library only.

  /usr/bin/python3 tools/nearfield-effect.py --magsep build/magsep --end-time 0.016 --jobs 2 \
      --out out/nearfield-effect

--case parallel runs examples/single-wire-parallel.yaml cut down instead (docs/validation.md,
"effect on the parallel example"): the analytic potential flow past the wire (the example's own
`fluid.solver: analytic` variant, in place of Navier-Stokes and its grid), the feed inserted
between 2.5 and 3 wire radii upstream of the wire's centre (x = 1.5-1.75 mm instead of
0.05-0.3 mm), --rate particles/s (default 5e4 instead of 1e5) and --end-time; the example's seed
1, then --seeds. The image uses image_permeability 1000 (the FEM's mu_r: at B0 = 0.5 T the wire
is below saturation, linear). The table adds the steps whose dipole cycles did not converge in
max_cycles and those rescued by Anderson mixing (summary.json "magnetic"). --b0 B sets the applied
field (T; the example's is 0.5 T, where the magnetite feed is saturated, chi_eff H0 = 1.5 H0 > Ms,
and the correction vanishes by construction).
"""
import argparse
import concurrent.futures
import importlib.util
import json
import os
import re
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location("modulus_study", os.path.join(here, "modulus-study.py"))
ms = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ms)


def cut_parallel(text, rate, b0):
    """examples/single-wire-parallel.yaml cut down (the module docstring)."""
    t = ms.sub_once(r"^  solver: navier-stokes.*$", "  solver: analytic", text, "fluid.solver")
    if b0 is not None:
        t = ms.sub_once(r"^  B0: \[0\.5, 0\.0, 0\.0\](.*)$", r"  B0: [%g, 0.0, 0.0]" % b0, t, "fem.B0")
    t = ms.sub_once(r"^  # flow: (\{type: cylinder-potential.*)$", r"  flow: \1", t, "the commented analytic flow")
    for key in ("grid", "boundaries", "coupling"):
        t = ms.sub_once(r"^  %s:.*\n(    .*\n)*" % key, "", t, "fluid." + key)
    t = ms.sub_once(r"region: \{type: box, min: \[5\.0e-5, (.*) max: \[3\.0e-4,",
                    r"region: {type: box, min: [1.5e-3, \1 max: [1.75e-3,", t, "insert.region")
    t = ms.sub_once(r"^      rate: .*$", "      rate: %g" % rate, t, "insert.rate")
    return t


def variant(text, nf, image, seed, end_time):
    t = ms.sub_once(r"(?m)^  end_time: .*$", "  end_time: %g" % end_time, text, "numerics.end_time")
    t = ms.sub_once(r"(?m)^seed: .*$", "seed: %d" % seed, t, "seed")
    extra = "  near_field: %s\n" % nf + ("  wall_image: true\n" if image else "")
    t = ms.sub_once(r"(?m)^magnetic:\n", "magnetic:\n" + extra, t, "magnetic:")
    if image and re.search(r"(?m)^    magnetic: true", t):
        t = ms.sub_once(r"(?m)^(    magnetic: true.*)$", r"\1\n    image_permeability: 1000", t, "the wire's magnetic: true")
    elif image:  # flow style: {type: cylinder, ..., magnetic: true}
        t = ms.sub_once(r"magnetic: true\}", "magnetic: true, image_permeability: 1000}", t, "the wire's magnetic: true")
    return t


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--magsep", default="build/magsep")
    ap.add_argument("--end-time", type=float, default=0.016)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seeds", default="43", help="extra seeds for none and pair (comma list, empty: none)")
    ap.add_argument("--out", default="out/nearfield-effect")
    ap.add_argument("--case", default="default", choices=("default", "parallel"),
                    help="default: the built-in case; parallel: examples/single-wire-parallel.yaml cut down")
    ap.add_argument("--rate", type=float, default=5e4, help="--case parallel: insertion rate (particles/s)")
    ap.add_argument("--b0", type=float, default=None, help="--case parallel: applied field B0 along x (T) instead of "
                    "the example's 0.5 T (at 0.5 T the magnetite feed is saturated and the correction vanishes)")
    ap.add_argument("--variants", default="", help="comma list of the variants with seed 42 (default 1 for parallel) "
                    "(default: none,pair,pair-hybrid,none+image,pair+image)")
    ap.add_argument("--only", default="", help="comma list of variant names to run (default all)")
    a = ap.parse_args()
    if a.case == "parallel":
        base = cut_parallel(open(os.path.join(here, "..", "examples", "single-wire-parallel.yaml")).read(), a.rate, a.b0)
        seed0 = 1
    else:
        base = subprocess.run([a.magsep, "run", "--print-default"], check=True, capture_output=True, text=True).stdout
        seed0 = 42
    wire_len = float(ms.number(r"max: \[[^,]+, [^,]+, ([0-9.eE+-]+)\]", base, "domain z extent"))
    runs = [(v, v.split("+")[0], v.endswith("+image"), seed0) for v in
            (a.variants or "none,pair,pair-hybrid,none+image,pair+image").split(",")]
    for s in [x for x in a.seeds.split(",") if x]:
        runs += [("none seed %s" % s, "none", False, int(s)), ("pair seed %s" % s, "pair", False, int(s))]
    if a.only:
        keep = a.only.split(",")
        runs = [r for r in runs if r[0] in keep]
    os.makedirs(a.out, exist_ok=True)

    def one(r):
        name, nf, image, seed = r
        tag = name.replace(" ", "_").replace("+", "_")
        path = os.path.join(a.out, tag + ".yaml")
        open(path, "w").write(variant(base, nf, image, seed, a.end_time))
        d = os.path.join(a.out, tag)
        if not (os.path.exists(os.path.join(d, "summary.json")) and
                '"completed"' in open(os.path.join(d, "summary.json")).read()):
            subprocess.run(["nice", a.magsep, "run", path, "-o", d, "--quiet", "--threads", "1", "--overwrite"])
        m = ms.metrics(d, wire_len)  # a run that stopped (summary status "failed") is tabulated as far as it got
        ag = ms.read_csv(os.path.join(d, "aggregates.csv"))
        last = ag[-1] if ag else {}
        m["mean_size"] = float(last.get("mean_size", "nan"))
        m["max_size"] = int(float(last.get("max_size", "0")))
        m["in_aggregates"] = int(float(last.get("in_aggregates", "0")))
        mag = json.load(open(os.path.join(d, "summary.json"))).get("magnetic", {})
        m["nonconv"] = mag.get("nonconverged_steps", -1)
        m["rescued"] = mag.get("rescued_steps", -1)
        return name, m

    with concurrent.futures.ThreadPoolExecutor(a.jobs) as ex:
        res = list(ex.map(one, runs))
    print("| variant | captured / inserted | efficiency | phi | r_b/a at 0 | mean r_b/a upstream | mean aggregate size | "
          "largest | in aggregates | not converged / rescued steps | wall (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, m in res:
        if m["status"] != "completed":
            name += " (%s at step %s)" % (m["status"], m["steps"])
        print("| %s | %d / %d | %.4f | %.4f | %.3f | %.3f | %.2f | %d | %d | %d / %d | %.0f |" % (
            name, m["captured"], m["inserted"], m["efficiency"], m["phi"], m["rb_up"], m["rb_mean"], m["mean_size"],
            m["max_size"], m["in_aggregates"], m["nonconv"], m["rescued"], m["wall_s"] or float("nan")))


if __name__ == "__main__":
    sys.exit(main())
