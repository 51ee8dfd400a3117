#!/usr/bin/python3
"""bench-figures.py: times python/magrec_plot.py on whole result directories. A measurement
for docs/performance.md (issue 18 item 4), not a test: nothing is asserted.

Usage:
  scripts/bench-figures.py [--rows N ...] [--dir RESULT_DIR ...] [--repeat R] [--script PATH]
                           [--work DIR] [--no-fork]
  scripts/bench-figures.py --magrec BIN [--magrec OTHER_BIN ...] [--repeat R]

--rows N   makes a synthetic result of N rows (motion.csv at 0.1 s steps with tumbling angles
           that wrap, rates, a dipole angle, 20 000-nT field components and 300-nT Gaussian
           residuals; a report.json with diagnostics and 14 parameters) under --work
           (default: a temporary directory) and times the script on it; default 200000.
--dir DIR  times the script on an existing result (e.g. `magrec fit` of the bundled example,
           written with --no-plot); the figures are written under --work, DIR is not modified.
--script   another version of the script (e.g. `git show REV:python/magrec_plot.py > old.py`)
--no-fork  sets MAGREC_PLOT_NO_FORK=1 (fit.pdf drawn after fit.png in the same process).
--magrec BIN (repeatable) instead times the figures inside `BIN fit`, blind, on the bundled
           example (examples/aist-2013-05-16), R runs interleaved across the binaries: the
           command's wall time and the figures' share of it, from the later of report.json and
           motion.csv written to the command's end (since the warm start, python3 and matplotlib
           load while the fit runs, so that share is what the user waits for the figures).

For every input the script runs R times (default 3); the table gives the wall time and the CPU
time (user + system of the script and of its forked PDF writer), minimum and median, the peak
RSS, and the load average before and after (the machine may be shared: say so with the
figures). The phases of the last run (the script's --timing) follow the table.
"""

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_SCRIPT = os.path.join(HERE, "..", "python", "magrec_plot.py")
T1 = np.datetime64("2013-05-16T20:25:29.000")


def make_synthetic(directory, rows, step_s=0.1, seed=1):
    """A motion.csv / report.json pair of `rows` rows (docs/design.md section 4 columns)."""
    os.makedirs(directory, exist_ok=True)
    rng = np.random.default_rng(seed)
    t = np.arange(rows) * step_s
    stamps = np.datetime_as_string(T1 + (t * 1000).round().astype("timedelta64[ms]"), unit="ms")
    bias = [1213.7, -776.2, 414.1]
    wrap = lambda a: np.remainder(a + 180.0, 360.0) - 180.0  # noqa: E731
    cols = [
        np.cos(1e-3 * t), np.sin(1e-3 * t), np.zeros(rows), np.zeros(rows),
        3.7 * np.sin(2e-3 * t), 3.7 * np.sin(2e-3 * t + 1.0), 3.7 * np.cos(2e-3 * t),
        wrap(40.0 + 2.5 * t), 60.0 + 10.0 * np.sin(0.01 * t), wrap(-100.0 - 4.0 * t),
        90.0 + 45.0 * np.cos(0.015 * t),
    ]
    cols += [20000.0 * np.sin(4e-3 * t + 1.1 * i) + bias[i] for i in range(3)]
    cols += [rng.normal(0.0, 300.0, rows) for _ in range(3)]
    table = np.column_stack(cols)
    formats = ["%.9f"] * 4 + ["%.6f"] * 3 + ["%.4f"] * 4 + ["%.3f"] * 6
    with open(os.path.join(directory, "motion.csv"), "w") as f:
        f.write("time,q0,q1,q2,q3,omega1,omega2,omega3,psi,theta,phi,delta,h1_model,h2_model,h3_model,"
                "res1,res2,res3\n")
        row_format = "%sZ," + ",".join(formats) + "\n"
        for k in range(rows):
            f.write(row_format % ((stamps[k],) + tuple(table[k])))
    names = ["lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3",
             "omega1", "omega2", "omega3", "theta1", "theta2", "theta3"]
    corr = np.eye(len(names)) * 0.5 + 0.5 * np.corrcoef(rng.normal(size=(len(names), 40)))
    report = {
        "N": rows, "t1": str(stamps[0]) + "Z", "tN": str(stamps[-1]) + "Z", "sigma_nT": 300.0,
        "bias_nT": bias, "converged": True, "iterations": 9,
        "parameters": {n: {"value": 0.1 * (i + 1), "sigma": 1e-3 * (i + 1), "unit": "1"} for i, n in enumerate(names)},
        "parameter_order": names, "correlation": corr.tolist(),
        "diagnostics": {
            "residual_rms_nT": [300.0, 301.0, 299.0], "lag1_autocorrelation": [0.01, -0.02, 0.0],
            "whiteness": {"test": "Ljung-Box", "lags": 20, "statistic": 18.0, "p_value": 0.6},
            "noise_nT": {"value": 298.0, "per_axis": [298.0, 299.0, 297.0], "method": "synthetic"},
            "sigma_ratio": 1.006, "samples_rejected": 0, "samples_downweighted": 0, "rejected": [],
            "verdict": "good", "reason": "synthetic benchmark input"},
    }
    with open(os.path.join(directory, "report.json"), "w") as f:
        json.dump(report, f)
    return directory


def run_once(script, result_dir, out_prefix, env, timing=False):
    args = ["/usr/bin/python3", script, result_dir, "--out-prefix", out_prefix]
    if timing:
        args.append("--timing")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit("bench-figures: %s exited with %d:\n%s" % (script, proc.returncode, proc.stderr))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc.stderr


def time_fit_figures(binaries, repeat, work):
    example = os.path.join(HERE, "..", "examples", "aist-2013-05-16", "session")
    results = {b: ([], []) for b in binaries}
    load_before = os.getloadavg()
    for _ in range(repeat):
        for b in binaries:
            out = os.path.join(work, "fit-out")
            shutil.rmtree(out, ignore_errors=True)
            start = time.time()
            proc = subprocess.run([b, "fit", "--tle", os.path.join(example, "satellite.tle"), "--measurements",
                                   os.path.join(example, "measurements.csv"), "--out", out, "--quiet"],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            end = time.time()
            if proc.returncode != 0 or not os.path.exists(os.path.join(out, "fit.png")):
                sys.exit("bench-figures: %s fit exited with %d:\n%s" % (b, proc.returncode, proc.stdout))
            written = max(os.stat(os.path.join(out, f)).st_mtime for f in ("report.json", "motion.csv"))
            results[b][0].append(end - start)
            results[b][1].append(end - written)
    load_after = os.getloadavg()
    print("%-40s %17s %26s" % ("magrec fit on the bundled example", "wall min / med", "figures min / med (all)"))
    for b, (walls, figures) in results.items():
        print("%-40s %7.2f / %5.2f s %7.2f / %5.2f s (%s)" % (
            b, min(walls), statistics.median(walls), min(figures), statistics.median(figures),
            " ".join("%.2f" % f for f in figures)))
    print("load average %.1f %.1f %.1f -> %.1f %.1f %.1f" % (*load_before, *load_after))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rows", type=int, action="append", default=None)
    parser.add_argument("--dir", action="append", default=[])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--script", default=DEFAULT_SCRIPT)
    parser.add_argument("--work", default=None)
    parser.add_argument("--no-fork", action="store_true")
    parser.add_argument("--magrec", action="append", default=[])
    args = parser.parse_args()
    work = args.work or tempfile.mkdtemp(prefix="bench-figures-")
    if args.magrec:
        return time_fit_figures([os.path.abspath(b) for b in args.magrec], args.repeat, work)
    env = dict(os.environ)
    if args.no_fork:
        env["MAGREC_PLOT_NO_FORK"] = "1"
    inputs = [(os.path.basename(os.path.normpath(d)), d) for d in args.dir]
    rows = args.rows if args.rows is not None else ([] if args.dir else [200000])
    for n in rows:
        if n < 2:
            sys.exit("bench-figures: --rows needs at least 2 rows")
        directory = os.path.join(work, "synthetic-%d" % n)
        if not os.path.exists(os.path.join(directory, "motion.csv")):
            make_synthetic(directory, n)
        inputs.append(("synthetic %d rows" % n, directory))
    script = os.path.abspath(args.script)
    supports_timing = "--timing" in open(script, encoding="utf-8").read()
    print("script: %s%s" % (script, "  (MAGREC_PLOT_NO_FORK=1)" if args.no_fork else ""))
    print("%-28s %7s %17s %17s %9s  %s" % ("input", "rows", "wall min / med", "CPU min / med", "peak RSS",
                                          "load average before -> after"))
    phases = []
    for name, directory in inputs:
        with open(os.path.join(directory, "motion.csv")) as f:
            n_rows = sum(1 for _ in f) - 1
        out_prefix = os.path.join(work, "out-%s-" % name.replace(" ", "_"))
        load_before = os.getloadavg()
        walls, cpus = [], []
        stderr = ""
        for r in range(args.repeat):
            wall, cpu, stderr = run_once(script, directory, out_prefix, env,
                                         timing=supports_timing and r == args.repeat - 1)
            walls.append(wall)
            cpus.append(cpu)
        load_after = os.getloadavg()
        rss_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
        print("%-28s %7d %7.2f / %5.2f s %7.2f / %5.2f s %6.0f MB  %.1f %.1f %.1f -> %.1f %.1f %.1f" % (
            name, n_rows, min(walls), statistics.median(walls), min(cpus), statistics.median(cpus), rss_mb,
            *load_before, *load_after))
        phases.append((name, [l for l in stderr.splitlines() if "timing:" in l]))
    for name, lines in phases:
        if lines:
            print("\nphases of the last run on %s:" % name)
            for line in lines:
                print("  " + line.split("timing: ", 1)[1])


if __name__ == "__main__":
    main()
