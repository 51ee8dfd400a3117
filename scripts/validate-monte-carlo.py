#!/usr/bin/python3
"""Monte-Carlo check of magrec's formal errors (issue 5, `make validate`).

Simulates R noise realisations of the bundled example (examples/aist-2013-05-16/case.toml, the
same sample times and truth, only [noise] seed differs), fits each with `magrec fit` started at
the truth, and compares, per parameter, the empirical standard deviation of the R estimates with
the mean formal sigma of the reports (the ratio must lie in [0.8, 1.25]) and the mean estimate
with the truth (within 3 standard errors, SD / sqrt(R)). Prints a Markdown table (also written to
OUT/monte-carlo.md, with every run's values in OUT/monte-carlo.json) and exits 1 when a check
fails.

Usage: scripts/validate-monte-carlo.py [--magrec build/bin/magrec] [--runs 100] [--jobs 2] [--out DIR]
"""
import argparse
import concurrent.futures
import json
import math
import os
import pathlib
import platform
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "aist-2013-05-16"
PARAMETERS = ["lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3"]
UNITS = {"lambda": "1", "mu": "1", "gamma": "rad", "alpha": "rad", "beta": "rad",
         "p1": "seed", "p2": "seed", "p3": "seed"}
RATIO_BOUNDS = (0.8, 1.25)
MAX_BIAS_STANDARD_ERRORS = 3.0


def case_text(noise_seed):
    """The example's case with an absolute TLE path and its own noise seed."""
    lines = []
    for line in (EXAMPLE / "case.toml").read_text().splitlines():
        if line.startswith("tle_file"):
            line = f'tle_file = "{EXAMPLE / "satellite-synthetic.tle"}"'
        lines.append(line)
        if line.strip() == "[noise]":
            lines.append(f"seed = {noise_seed}")
    return "\n".join(lines) + "\n"


def run(command):
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode not in (0, 1):
        raise RuntimeError(f"{' '.join(map(str, command))} exited {result.returncode}:\n{result.stderr}")
    return result.returncode


def one_realisation(magrec, out, k):
    work = out / f"run{k:03d}"
    work.mkdir(parents=True, exist_ok=True)
    case = work / "case.toml"
    case.write_text(case_text(1000 + k))
    session = work / "session"
    run([magrec, "--quiet", "simulate", "--config", case, "--out", session])
    code = run([magrec, "--quiet", "fit", "--no-plot", "--tle", session / "satellite.tle",
                "--measurements", session / "measurements.csv", "--initial", session / "truth.json",
                "--out", work / "fit"])
    report = json.loads((work / "fit" / "report.json").read_text())
    return {"run": k, "noise_seed": 1000 + k, "converged": report["converged"] and code == 0,
            "sigma_nT": report["sigma_nT"], "iterations": report["iterations"],
            "value": {p: report["parameters"][p]["value"] for p in PARAMETERS},
            "sigma": {p: report["parameters"][p]["sigma"] for p in PARAMETERS}}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--magrec", default=str(ROOT / "build" / "bin" / "magrec"))
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", default=str(ROOT / "build" / "validate"))
    args = parser.parse_args()
    if args.runs < 10:
        parser.error("--runs must be at least 10 for the statistics to mean anything")
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    truth = json.loads((EXAMPLE / "session" / "truth.json").read_text())["parameters"]
    truth = {p: (v["value"] if isinstance(v, dict) else v) for p, v in truth.items()}

    start = time.time()
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        runs = list(pool.map(lambda k: one_realisation(args.magrec, out, k), range(args.runs)))
    wall_s = time.time() - start

    failures = []
    not_converged = [r["run"] for r in runs if not r["converged"]]
    if not_converged:
        failures.append(f"fits not converged: runs {not_converged}")
    R = len(runs)
    rows = []
    for p in PARAMETERS:
        values = [r["value"][p] for r in runs]
        sigmas = [r["sigma"][p] for r in runs]
        mean = sum(values) / R
        sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (R - 1))
        mean_sigma = sum(sigmas) / R
        ratio = sd / mean_sigma
        z = (mean - truth[p]) / (sd / math.sqrt(R))
        ok = RATIO_BOUNDS[0] <= ratio <= RATIO_BOUNDS[1] and abs(z) <= MAX_BIAS_STANDARD_ERRORS
        if not ok:
            failures.append(f"{p}: SD/sigma = {ratio:.3f}, (mean - truth)/SE = {z:+.2f}")
        rows.append((p, UNITS[p], truth[p], mean, sd, mean_sigma, ratio, z, "ok" if ok else "FAIL"))

    sigma_res = [r["sigma_nT"] for r in runs]
    table = [
        f"Monte-Carlo: {R} noise realisations of examples/aist-2013-05-16 (N = 2098, simulated noise 817 nT),",
        f"each fitted from the truth; {wall_s:.0f} s wall with {args.jobs} jobs on {platform.node()} "
        f"({os.cpu_count()} cores). Residual sigma: mean {sum(sigma_res) / R:.1f} nT, "
        f"range {min(sigma_res):.1f}-{max(sigma_res):.1f} nT.",
        "",
        "| parameter | unit | truth | mean estimate | empirical SD | mean formal sigma | SD / sigma | (mean - truth) / SE | check |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for p, unit, t, mean, sd, ms, ratio, z, verdict in rows:
        table.append(f"| {p} | {unit} | {t:.6g} | {mean:.6g} | {sd:.3g} | {ms:.3g} | {ratio:.3f} | {z:+.2f} | {verdict} |")
    text = "\n".join(table) + "\n"
    print(text)
    (out / "monte-carlo.md").write_text(text)
    (out / "monte-carlo.json").write_text(json.dumps({"truth": truth, "runs": runs, "wall_s": wall_s}, indent=1))
    if failures:
        print("Monte-Carlo check FAILED:\n  " + "\n  ".join(failures), file=sys.stderr)
        return 1
    print(f"Monte-Carlo check passed: SD/sigma in [{RATIO_BOUNDS[0]}, {RATIO_BOUNDS[1]}] and mean within "
          f"{MAX_BIAS_STANDARD_ERRORS:g} SE of the truth for all {len(PARAMETERS)} parameters.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
