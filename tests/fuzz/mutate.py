#!/usr/bin/python3
"""Mutation campaign against `magsep check` (docs/reliability.md, "Refused input").

Takes the example and test case files and the test field maps, makes mutations (deleted,
duplicated and swapped lines, swapped values, extreme numbers, wrong types, random bytes,
control characters, truncation), and runs `magsep check` on each, best under the ASan+UBSan
build:

    cmake -S . -B build-asan -DMS_SANITIZE=ON -DCMAKE_BUILD_TYPE=Debug -DMS_OPENMP=OFF
    cmake --build build-asan -j2 --target magsep_cli
    /usr/bin/python3 tests/fuzz/mutate.py --magsep build-asan/magsep --seconds 120

Field maps are mutated and read through a small case that names them (`type: map`), so that the
map reader runs inside `check`. A run fails the campaign when it
  - is killed by a signal (a crash, an abort) or runs past --timeout seconds;
  - prints a sanitizer report (AddressSanitizer, LeakSanitizer, UBSan "runtime error:");
  - exits with a status other than 0 (accepted) or 2 (refused);
  - exits 2 without a message "FILE:LINE" naming the mutated case file.
Failing inputs are kept in --work/failures/ with their output. Stdlib only; deterministic for a
given --seed (the mutations, not the time budget: --seconds stops the campaign early).
Exit status: 0 no failure, 1 failures, 2 usage or setup error.
"""
import argparse
import concurrent.futures
import os
import random
import re
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

EXTREME = ["0", "-0", "1e308", "-1e308", "1e-320", "5e-324", "1e309", "nan", ".nan", ".inf", "-.inf", "inf",
           "9223372036854775807", "9223372036854775808", "-9223372036854775809", "18446744073709551616",
           "2147483648", "-2147483649", "4294967296", "-1", "1" * 400, "0x7fffffff", "1e", "--1", "+", "."]
WRONG = ["abc", "[1, 2, 3]", "{a: 1}", "[]", "{}", "true", "null", "~", "''", '""', "[[[[1]]]]",
         "!!str 1", "&a 1", "*a", "|\n  text", "'unterminated", '"\\x00"', "[1, [2, {b: [3]}]]"]
NUMBER = re.compile(rb"(?<![A-Za-z_])[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
SCALAR = re.compile(rb"(:\s+)([^\s\[\]{},#][^\[\]{},#\n]*)")


def mutate_text(data, rng):
    """One mutation of a text file (bytes -> bytes, and its name)."""
    lines = data.split(b"\n")
    kind = rng.choice(["delete", "duplicate", "swap_lines", "swap_values", "extreme", "wrong_type",
                       "random_bytes", "truncate", "control", "indent", "flip", "repeat_block"])
    n = len(lines)
    i = rng.randrange(n) if n else 0
    if kind == "delete" and n > 1:
        for _ in range(rng.choice([1, 1, 2, 5])):
            if len(lines) > 1:
                del lines[rng.randrange(len(lines))]
    elif kind == "duplicate":
        lines.insert(i, lines[i])
    elif kind == "swap_lines" and n > 1:
        j = rng.randrange(n)
        lines[i], lines[j] = lines[j], lines[i]
    elif kind == "repeat_block" and n > 2:
        j = rng.randrange(i, n)
        lines[j:j] = lines[i:j + 1] * rng.choice([1, 2, 10])
    elif kind in ("swap_values", "extreme", "wrong_type"):
        spots = [(k, m) for k, ln in enumerate(lines) for m in (NUMBER.finditer(ln) if kind != "wrong_type"
                                                                 else SCALAR.finditer(ln))]
        if not spots:
            return mutate_bytes(data, rng)
        k, m = rng.choice(spots)
        grp = 0 if kind != "wrong_type" else 2
        a, b = m.start(grp), m.end(grp)
        if kind == "extreme":
            new = rng.choice(EXTREME).encode()
        elif kind == "wrong_type":
            new = rng.choice(WRONG).encode()
        else:
            k2, m2 = rng.choice(spots)
            new = lines[k2][m2.start():m2.end()]
        lines[k] = lines[k][:a] + new + lines[k][b:]
    elif kind == "indent" and n:
        lines[i] = (b" " * rng.choice([1, 2, 3])) + lines[i] if rng.random() < 0.5 else lines[i].lstrip()
    elif kind == "control" and n:
        c = bytes([rng.choice([0, 1, 7, 8, 9, 11, 12, 13, 27, 127, 0xff, 0xfe, 0xc3])])
        p = rng.randrange(len(lines[i]) + 1)
        lines[i] = lines[i][:p] + c + lines[i][p:]
    else:
        return mutate_bytes(data, rng)
    return b"\n".join(lines), kind


def mutate_bytes(data, rng):
    kind = rng.choice(["random_bytes", "truncate", "flip"])
    b = bytearray(data)
    if kind == "truncate" or not b:
        return bytes(b[:rng.randrange(len(b) + 1)]), "truncate"
    if kind == "flip":
        for _ in range(rng.choice([1, 2, 8])):
            p = rng.randrange(len(b))
            b[p] ^= 1 << rng.randrange(8)
        return bytes(b), "flip"
    p = rng.randrange(len(b) + 1)
    return bytes(b[:p]) + os.urandom(0) + bytes(rng.randrange(256) for _ in range(rng.choice([1, 4, 64]))) + bytes(b[p:]), kind


def inputs():
    cases = []
    for d in ("examples", "tests/data/cases"):
        full = os.path.join(ROOT, d)
        for dirpath, _, files in os.walk(full):
            cases += [os.path.join(dirpath, f) for f in sorted(files) if f.endswith((".yaml", ".yml"))]
    maps = [os.path.join(ROOT, "tests/data/field/comsol_linear.txt")]
    return sorted(cases), [m for m in maps if os.path.exists(m)]


MAP_CASE = """name: fuzz-map
domain: {min: [0.0, -0.0005, 0.001], max: [0.0015, 0.001, 0.0025]}
materials:
  - {name: steel, density: 7900.0, youngs_modulus: 2.0e11, poisson_ratio: 0.3, restitution: 0.5, friction: 0.3}
particles:
  - name: p
    material: steel
    size: {diameter: 1.0e-4}
    insert: {count: 5, region: {type: box, min: [0.0002, 0.0, 0.0012], max: [0.0012, 0.0005, 0.0022]}}
field:
  - {type: map, file: %s}
numerics: {dt: 1.0e-6, end_time: 1.0e-5}
"""

SAN = re.compile(r"AddressSanitizer|LeakSanitizer|runtime error:|UndefinedBehaviorSanitizer")


def run_check(magsep, path, timeout, retry=True):
    env = dict(os.environ)
    env.setdefault("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=0:exitcode=99")
    env.setdefault("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=0")
    env["OMP_NUM_THREADS"] = "1"
    try:
        p = subprocess.run([magsep, "check", os.path.basename(path)], cwd=os.path.dirname(path), env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout)
        return p.returncode, p.stdout.decode("utf-8", "replace") + p.stderr.decode("utf-8", "replace")
    except subprocess.TimeoutExpired:
        if retry:  # a loaded machine (start-up alone takes seconds): once more with 4 times the time
            return run_check(magsep, path, 4 * timeout, False)
        return None, "timed out after %g s (and after %g s before)" % (timeout, timeout / 4)


def verdict(rc, out, name):
    if rc is None:
        return "timeout"
    if rc < 0:
        return "killed by signal %d" % -rc
    if SAN.search(out):
        return "sanitizer report"
    if rc not in (0, 2):
        return "exit status %d" % rc
    if rc == 2 and not re.search(re.escape(name) + r":\d+", out):
        return "exit 2 without a %s:LINE message" % name
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--magsep", default=os.path.join(ROOT, "build-asan", "magsep"))
    ap.add_argument("--seconds", type=float, default=120.0, help="total time budget (default 120)")
    ap.add_argument("--count", type=int, default=1000, help="most mutations (default 1000)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=4, help="runs at a time (default 4)")
    ap.add_argument("--timeout", type=float, default=30.0, help="per run (default 30 s)")
    ap.add_argument("--maps", type=float, default=0.25, help="share of map mutations (default 0.25)")
    ap.add_argument("--work", default=None, help="work folder (default: a fresh one in $TMPDIR)")
    a = ap.parse_args()
    a.magsep = os.path.abspath(a.magsep)
    if not os.access(a.magsep, os.X_OK):
        print("mutate.py: no magsep binary at %s (build the ASan tree first, see --help)" % a.magsep, file=sys.stderr)
        return 2
    cases, maps = inputs()
    if not cases:
        print("mutate.py: no case files found under %s" % ROOT, file=sys.stderr)
        return 2
    work = a.work or os.path.join(os.environ.get("TMPDIR", "/tmp"), "magsep-mutate-%d" % os.getpid())
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(os.path.join(work, "failures"))
    rng = random.Random(a.seed)
    t0 = time.monotonic()
    stats = {"accepted": 0, "refused": 0}
    failures = []
    done = 0

    def make(k):
        """Mutation k (in order, so that a seed gives the same mutations): (folder, file, what)."""
        sub = os.path.join(work, "m%05d" % k)
        os.makedirs(sub)
        if maps and rng.random() < a.maps:
            src = rng.choice(maps)
            data, kind = mutate_text(open(src, "rb").read(), rng)
            mname = "map_" + os.path.basename(src)
            open(os.path.join(sub, mname), "wb").write(data)
            name = "case_map.yaml"
            open(os.path.join(sub, name), "w").write(MAP_CASE % mname)
            return sub, name, "map %s (%s)" % (os.path.relpath(src, ROOT), kind)
        src = rng.choice(cases)
        data, kind = mutate_text(open(src, "rb").read(), rng)
        name = os.path.basename(src)
        open(os.path.join(sub, name), "wb").write(data)
        # files the case names next to it (meshes, maps) stay reachable
        for f in os.listdir(os.path.dirname(src)):
            if f != name and not f.endswith((".yaml", ".yml", ".md")):
                p = os.path.join(os.path.dirname(src), f)
                if os.path.isfile(p):
                    os.symlink(p, os.path.join(sub, f))
        return sub, name, "case %s (%s)" % (os.path.relpath(src, ROOT), kind)

    # Runs in parallel (--jobs): most of a run's time is process start-up (the shared libraries).
    with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        pending = {}
        k = 0
        while pending or (k < a.count and time.monotonic() - t0 <= a.seconds):
            while len(pending) < 2 * a.jobs and k < a.count and time.monotonic() - t0 <= a.seconds:
                sub, name, what = make(k)
                pending[pool.submit(run_check, a.magsep, os.path.join(sub, name), a.timeout)] = (k, sub, name, what)
                k += 1
            if not pending:
                break
            fin, _ = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for fu in fin:
                kk, sub, name, what = pending.pop(fu)
                rc, out = fu.result()
                done += 1
                bad = verdict(rc, out, name)
                if bad:
                    failures.append((what, bad, sub))
                    keep = os.path.join(work, "failures", "m%05d" % kk)
                    shutil.copytree(sub, keep, symlinks=True)
                    open(os.path.join(keep, "output.txt"), "w").write(out)
                    print("FAIL %s: %s (kept in %s)" % (what, bad, keep), file=sys.stderr)
                    for line in out.splitlines()[:6]:
                        print("    | " + line, file=sys.stderr)
                else:
                    stats["accepted" if rc == 0 else "refused"] += 1
                shutil.rmtree(sub)
    dt = time.monotonic() - t0
    print("mutate.py: %d mutations of %d case files and %d maps in %.1f s (seed %d, %s): %d refused, %d accepted, "
          "%d failures" % (done, len(cases), len(maps), dt, a.seed, os.path.basename(a.magsep) + " at " +
                           os.path.dirname(os.path.abspath(a.magsep)), stats["refused"], stats["accepted"], len(failures)))
    if not failures and not a.work:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
