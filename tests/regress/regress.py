#!/usr/bin/python3
"""Regression tier (tests/regress/README.md): run a short case, read its key outputs and compare
them with the stored reference values and per-quantity tolerances of tests/regress/NAME.json.

usage: regress.py check  NAME --magsep BIN --work DIR     compare (exit 1 on a difference)
       regress.py update NAME --magsep BIN --work DIR     rewrite the reference values (only
                                                           tools/regress-update.sh calls this)
       regress.py probe  NAME --magsep BIN --work DIR     run twice more, with every density and
                                                           Young's modulus x (1 + 1e-12) and with
                                                           dt x (1 + 1e-12), and print how far
                                                           each quantity moves; a case with a
                                                           magnetic section once more with
                                                           magnetic.tol 1e-12 (what the dipole
                                                           solver's tolerance itself moves)

The reference file:
  {"case": "tests/data/cases/X.yaml",         path from the source tree
   "threads": 1,
   "edits": [["^(\\s*end_time:\\s*).*$", "\\g<1>2.0e-3"]],   regex replacements on the case text
   "quantities": {NAME: {"from": SOURCE, "value": V, "abs": A, "rel": R, "why": "..."}}}
A quantity passes when |x - V| <= A + R |V|. SOURCE is one of
  "summary:KEY.KEY"                         a number in summary.json
  "csv:FILE:COLUMN:ROW"                     row index (negative from the end) of a CSV column
  "csv:FILE:COLUMN:STAT"                    STAT = mean, max, min, sum, count, meanabs
  "vtk:last:ARRAY:STAT"                     the last particle snapshot; STAT = meannorm, maxnorm,
                                            mean (first component) and the CSV ones
Standard library only (the system interpreter).
"""
import csv
import importlib.util
import json
import math
import os
import re
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.dirname(os.path.dirname(HERE))


def load_vtk_reader():
    spec = importlib.util.spec_from_file_location("vtk_read", os.path.join(SRC, "tests", "tools", "vtk_read.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def stat(values, how):
    if how == "count":
        return float(len(values))
    if not values:
        return 0.0
    if how == "mean":
        return sum(values) / len(values)
    if how == "meanabs":
        return sum(abs(v) for v in values) / len(values)
    if how == "max":
        return max(values)
    if how == "min":
        return min(values)
    if how == "sum":
        return sum(values)
    raise SystemExit("regress: unknown statistic '%s'" % how)


def extract(out, source):
    kind, _, rest = source.partition(":")
    if kind == "summary":
        v = json.load(open(os.path.join(out, "summary.json")))
        for k in rest.split("."):
            v = v[int(k)] if isinstance(v, list) else v[k]
        return float(v)
    if kind == "csv":
        fname, col, sel = rest.split(":")
        with open(os.path.join(out, fname), newline="") as f:
            rows = list(csv.DictReader(f))
        if re.fullmatch(r"-?\d+", sel):
            return float(rows[int(sel)][col])
        return stat([float(r[col]) for r in rows], sel)
    if kind == "vtk":
        which, array, how = rest.split(":")
        snaps = sorted(os.listdir(os.path.join(out, "particles")))
        snaps = [s for s in snaps if s.endswith(".vtp")]
        path = os.path.join(out, "particles", snaps[-1] if which == "last" else snaps[int(which)])
        V = load_vtk_reader()
        got = {}
        orig = V.summarize

        def grab(elem, app, endian, n, where):
            s, values = orig(elem, app, endian, n, where)
            got[s["name"]] = (s["ncomp"], values)
            return s, values
        V.summarize = grab
        V.read_dataset(path)
        nc, vals = got[array]
        tuples = [vals[i:i + nc] for i in range(0, len(vals), nc)]
        if how in ("meannorm", "maxnorm"):
            norms = [math.sqrt(sum(c * c for c in t)) for t in tuples]
            return stat(norms, "mean" if how == "meannorm" else "max")
        return stat([t[0] for t in tuples], how)
    raise SystemExit("regress: unknown source '%s'" % source)


def case_text(ref):
    text = open(os.path.join(SRC, ref["case"])).read()
    for pat, rep in ref.get("edits", []):
        text, n = re.subn(pat, rep, text, flags=re.M)
        if n == 0:
            raise SystemExit("regress: edit %r matched nothing in %s" % (pat, ref["case"]))
    return text


def run_case(ref, magsep, work, tag, factor=None, dt_factor=None, mag_tol=None):
    text = case_text(ref)
    if mag_tol is not None:
        # the dipole solver's tolerance (magnetic.tol, default 1e-6) replaced by mag_tol
        if re.search(r"^magnetic:\n(?:  .*\n)*?  tol:", text, flags=re.M):
            raise SystemExit("regress: the case sets magnetic.tol: the tolerance probe would need to replace it")
        text, n = re.subn(r"^magnetic:\n", "magnetic:\n  tol: %r\n" % mag_tol, text, count=1, flags=re.M)
        if n != 1:
            raise SystemExit("regress: no magnetic section for the tolerance probe")
    if dt_factor is not None:
        def scale_dt(m):
            return m.group(1) + repr(float(m.group(2)) * dt_factor)
        text, n = re.subn(r"^(\s*dt:\s*)([-+0-9.eE]+)", scale_dt, text, flags=re.M)
        if n != 1:
            raise SystemExit("regress: no numerics.dt to perturb")
    if factor is not None:
        # a round-off-sized change of the dynamics that leaves the time grid (insertion times,
        # output times) alone: every density and Young's modulus scaled by `factor`
        def scale(m):
            return m.group(1) + repr(float(m.group(2)) * factor)
        text, n = re.subn(r"((?:^|[{,\s])(?:density|youngs_modulus):\s*)([-+0-9.eE]+)", scale, text, flags=re.M)
        if n == 0:
            raise SystemExit("regress: nothing to perturb")
    os.makedirs(work, exist_ok=True)
    case = os.path.join(work, tag + ".yaml")
    open(case, "w").write(text)
    out = os.path.join(work, tag)
    cmd = [magsep, "run", case, "-o", out, "--quiet", "--overwrite", "--threads", str(ref.get("threads", 1))]
    env = dict(os.environ)
    env.setdefault("OMP_WAIT_POLICY", "passive")
    r = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if r.returncode != 0:
        sys.stdout.write(r.stdout)
        raise SystemExit("regress: %s exited with %d" % (" ".join(cmd), r.returncode))
    return out


def main(argv):
    if len(argv) != 7 or argv[1] not in ("check", "update", "probe") or argv[3] != "--magsep" or argv[5] != "--work":
        raise SystemExit(__doc__)
    mode, name, magsep, work = argv[1], argv[2], argv[4], argv[6]
    path = os.path.join(HERE, name + ".json")
    ref = json.load(open(path))
    out = run_case(ref, magsep, work, name)
    q = ref["quantities"]
    if mode == "update":
        for k, spec in q.items():
            spec["value"] = extract(out, spec["from"])
            print("%-28s %.10g" % (k, spec["value"]))
        with open(path, "w") as f:
            json.dump(ref, f, indent=2)
            f.write("\n")
        return 0
    if mode == "probe":
        out2 = run_case(ref, magsep, work, name + "-probe-mat", factor=1.0 + 1e-12)
        out3 = run_case(ref, magsep, work, name + "-probe-dt", dt_factor=1.0 + 1e-12)
        # magnetic.tol 1e-6 -> 1e-12: not round-off but the solver's own error, which a chaotic
        # run amplifies like any other perturbation (the why of a moment or force quantity says
        # which of the two its tolerance covers)
        magnetic = re.search(r"^magnetic:\n(?:  .*\n)*?  model: (?!none)", case_text(ref), flags=re.M) is not None
        out4 = run_case(ref, magsep, work, name + "-probe-tol", mag_tol=1e-12) if magnetic else None
        print("%-28s %16s %10s %10s %10s %10s" % ("quantity", "value", "|d| mat", "|d| dt", "|d| tol", "allowed"))
        for k, spec in q.items():
            a, b, c = extract(out, spec["from"]), extract(out2, spec["from"]), extract(out3, spec["from"])
            d = "%10.3g" % abs(a - extract(out4, spec["from"])) if out4 else "%10s" % "-"
            tol = spec.get("abs", 0.0) + spec.get("rel", 0.0) * abs(spec.get("value", a))
            print("%-28s %16.9g %10.3g %10.3g %s %10.3g" % (k, a, abs(a - b), abs(a - c), d, tol))
        return 0
    bad = 0
    for k, spec in q.items():
        x = extract(out, spec["from"])
        v = spec["value"]
        tol = spec.get("abs", 0.0) + spec.get("rel", 0.0) * abs(v)
        ok = abs(x - v) <= tol
        print("%-4s %-28s %16.9g  reference %16.9g  |diff| %9.3g <= %9.3g  (%s)"
              % ("ok" if ok else "FAIL", k, x, v, abs(x - v), tol, spec["from"]))
        bad += 0 if ok else 1
    if bad:
        print("regress %s: %d of %d quantities differ from tests/regress/%s.json. If the change is "
              "intended, regenerate the references with tools/regress-update.sh %s and say why in the commit."
              % (name, bad, len(q), name, name))
        return 1
    print("regress %s: all %d quantities within tolerance" % (name, len(q)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
