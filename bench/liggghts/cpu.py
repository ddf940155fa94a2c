#!/usr/bin/env python3
"""magsep against LIGGGHTS on the settled bed of `magsep bench dem-settle` by PROCESSOR time
(bench/README.md, "dem-settle"): on a shared machine the wall time of a run is mostly waiting for
a core, so each program's rate is its CPU time (user + system) over the timed steps alone.

    bench/liggghts/cpu.py [--layers L] [--reps R] [--settle S0] [--steps S] [--threads T] MAGSEP_BINARY...

magsep: `bench dem-settle` prints the CPU seconds of its timed steps (cpu_s=). LIGGGHTS
(dem-settle.in): the CPU time of the process is read from /proc when the settling ends (the line
"SETTLED" that the input prints) and again when the process ends (wait4); the difference is the
timed run (its set-up, one neighbour build, included). Both settle until the bed is at rest (the
same kinetic-energy criterion), at most --settle steps; the contacts per sphere of the two beds
are printed and a warning is given when they differ by more than 3 %. The binaries and LIGGGHTS run alternately in each of
R repetitions; the best of each and the ratios are printed at the end. One thread each unless
--threads (magsep only; CPU time is then summed over the threads).
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
TCK = os.sysconf("SC_CLK_TCK")


def proc_cpu(pid):
    with open(f"/proc/{pid}/stat") as f:
        s = f.read()
    fields = s[s.rindex(")") + 2:].split()
    return (int(fields[11]) + int(fields[12])) / TCK  # utime, stime


def run_liggghts(layers, settle, steps, tmp):
    # stdbuf -oL: LIGGGHTS writes its screen output through C stdio, block-buffered into a pipe,
    # and the "Loop time" line of the settling run must arrive when it is written
    cmd = ["stdbuf", "-oL", "liggghts", "-in", os.path.join(HERE, "dem-settle.in"), "-var", "LAYERS", str(layers),
           "-var", "SETTLE", str(settle), "-var", "STEPS", str(steps), "-log", "none"]
    p = subprocess.Popen(cmd, cwd=tmp, stdout=subprocess.PIPE, text=True, bufsize=1)
    c0 = None
    lines = []
    settled = ""
    for line in p.stdout:
        lines.append(line)
        if c0 is None and line.startswith("SETTLED"):
            c0 = proc_cpu(p.pid)
            settled = line.strip()
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0 or c0 is None:
        sys.stderr.write("".join(lines[-20:]))
        raise SystemExit(f"cpu.py: liggghts failed (exit {p.returncode})")
    c1 = ru.ru_utime + ru.ru_stime
    # the last thermo line of the timed run: step atoms ke c_cns (sum over atoms of contacts)
    thermo = [l.split() for l in lines if re.match(r"^\s*\d+\s+\d+\s+\S+\s+\S+\s*$", l)]
    atoms = int(thermo[-1][1]) if thermo else 0
    cns = float(thermo[-1][3]) if thermo else float("nan")
    loop = [float(l.split()[3]) for l in lines if l.startswith("Loop time of")]
    return c1 - c0, atoms, cns / atoms if atoms else float("nan"), loop[-1], settled


def run_magsep(binary, n, settle, steps, threads):
    cmd = [binary, "bench", "dem-settle", "--n", str(n), "--settle", str(settle), "--steps", str(steps),
           "--threads", str(threads)]
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    line = r.stdout.strip().splitlines()[-1]
    kv = dict(re.findall(r"(\w+)=(\S+)", line))
    cm = re.search(r"contacts per particle ([0-9.]+)", r.stderr)
    sm = re.search(r"settling: (\d+) steps", r.stderr)
    return float(kv["cpu_s"]), kv, (cm.group(1) if cm else "?"), (sm.group(1) if sm else "?")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--layers", type=int, default=20)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--settle", type=int, default=60000)  # the most settling steps; both stop at rest
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--no-liggghts", action="store_true")
    ap.add_argument("binaries", nargs="*")
    a = ap.parse_args()
    n = 400 * a.layers
    os.environ["OMP_NUM_THREADS"] = str(a.threads)
    os.environ["OMP_WAIT_POLICY"] = "passive"
    best = {}
    cpp_m, cpp_l = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(1, a.reps + 1):
            for b in a.binaries:
                c, kv, cpp, sst = run_magsep(b, n, a.settle, a.steps, a.threads)
                rate = n * a.steps / c
                print(f"run {r}: {b}: {rate:.4g} particle-steps per CPU s ({c:.3f} CPU s, "
                      f"{kv.get('particle_steps_per_s')} per wall s, neighbours {kv.get('neighbours_per_particle')}, "
                      f"contacts {cpp} per particle, settled in {sst} steps, digest {kv.get('digest')})", flush=True)
                if cpp != "?": cpp_m.append(float(cpp))
                best[b] = max(best.get(b, 0.0), rate)
            if not a.no_liggghts:
                c, atoms, cpp, loop, settled = run_liggghts(a.layers, a.settle, a.steps, tmp)
                rate = atoms * a.steps / c
                print(f"run {r}: LIGGGHTS: {rate:.4g} particle-steps per CPU s ({c:.3f} CPU s, loop {loop:.3f} wall s, "
                      f"{atoms} spheres, contact/atom {cpp:.2f}; {settled})", flush=True)
                cpp_l.append(cpp)
                best["LIGGGHTS"] = max(best.get("LIGGGHTS", 0.0), rate)
    if cpp_m and cpp_l and abs(max(cpp_m) / max(cpp_l) - 1.0) > 0.03:
        print(f"WARNING: the beds differ: magsep {max(cpp_m):.2f}, LIGGGHTS {max(cpp_l):.2f} contacts per sphere "
              f"(not at rest? raise --settle)")
    for b in a.binaries:
        s = f"best: {b} {best[b]:.4g} particle-steps per CPU s"
        if "LIGGGHTS" in best:
            s += f", LIGGGHTS {best['LIGGGHTS']:.4g}, ratio {best[b] / best['LIGGGHTS']:.3f}"
            if cpp_m and cpp_l:  # the same ratio per contact-step (the beds' contact counts differ by a few %)
                s += f" (per contact-step {best[b] * max(cpp_m) / (best['LIGGGHTS'] * max(cpp_l)):.3f})"
        print(s)


if __name__ == "__main__":
    main()
