#!/usr/bin/python3
"""Blind-recovery sweep through the command line (`make sweep`): random sessions across the range
issue 5 asks for, each simulated with `magrec simulate`, reconstructed by `magrec fit` from no
prior (the global search) and, for reference, by `magrec fit --initial truth.json`.

A session counts as recovered when the blind fit's Phi is within 0.1 % of the truth-started fit's
and every parameter lies within 4 formal sigma of the truth (the recovery suite's criterion).
Ranges: rate 0.01-100 deg/s (log-uniform), span 10 min - 12 h, sampling 0.1-60 s but at most
--max-samples samples (the step is raised to fit) and at least 8 samples per turn where the rate
allows, noise 10-1000 nT, 0-2 gaps, inclinations 51.6, 64.9, 97.5 deg, random physical lambda, mu,
dipole, misalignment (< 0.2 rad), attitude and rotation axis, hard-iron bias up to 1e5 nT.

Prints one row per session and a summary; writes OUT/sweep.json. Exit 0 always (a measurement,
not a test): the recovery suite in tests/recovery is the test.

Usage: scripts/sweep-recovery.py [--magrec build/bin/magrec] [--sessions 20] [--seed 1] [--out DIR]
"""
import argparse
import json
import math
import pathlib
import random
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
TLES = {
    51.6: ("1 90001U 24001A   24100.50000000  .00001000  00000-0  20000-4 0  9996",
           "2 90001  51.6400 200.0000 0005000  80.0000 280.0000 15.50000000    15", "2024-04-09T12:00:00Z"),
    64.9: ("1 39133U 13015D   13136.50000000  .00000500  00000-0  50000-4 0  9992",
           "2 39133  64.8700 123.4567 0009000 200.0000 160.0000 14.98000000  4109", "2013-05-16T12:00:00Z"),
    97.5: ("1 90002U 24002A   24100.50000000  .00000200  00000-0  10000-4 0  9998",
           "2 90002  97.5000  45.0000 0012000 120.0000 240.0000 14.60000000    17", "2024-04-09T12:00:00Z"),
}
PARAMETERS = ["lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3"]


def random_case(rng, max_samples):
    inclination = rng.choice(sorted(TLES))
    line1, line2, epoch = TLES[inclination]
    rate = 10 ** rng.uniform(-2, 2)
    span_min = 10 ** rng.uniform(math.log10(10), math.log10(720))
    step = 10 ** rng.uniform(-1, math.log10(60))
    step = max(step, span_min * 60 / max_samples)
    # Keep the rotation resolvable: at least 8 samples per turn where the span allows.
    step = min(step, max(0.1, 360.0 / rate / 8), 60.0)
    step = max(step, span_min * 60 / max_samples)
    while True:
        lam, mu = rng.uniform(0.5, 1.9), rng.uniform(-0.9, 0.9)
        if lam * (1 - mu) <= 1.95 and 1 + lam * mu > 0.05:
            break
    axis = [rng.gauss(0, 1) for _ in range(3)]
    norm = math.sqrt(sum(a * a for a in axis))
    omega = [a / norm * rate * math.pi / 180 for a in axis]
    q = [rng.gauss(0, 1) for _ in range(4)]
    qn = math.sqrt(sum(a * a for a in q))
    start_offset_h = rng.uniform(1, 20)
    t1 = epoch.replace("12:00:00Z", f"{12 + int(start_offset_h) % 12:02d}:{int(start_offset_h * 60) % 60:02d}:00Z")
    return {
        "inclination": inclination, "tle": f"{line1}\n{line2}\n", "t1": t1, "rate_deg_s": rate,
        "span_min": span_min, "step_s": step, "gaps": rng.choice([0, 0, 1, 2]),
        "sigma_nT": 10 ** rng.uniform(1, 3), "seed": rng.randrange(1, 10**6),
        "lambda": lam, "mu": mu, "gamma": rng.uniform(-0.2, 0.2), "alpha": rng.uniform(-0.2, 0.2),
        "beta": rng.uniform(-0.2, 0.2), "p": [rng.uniform(-8e-5, 8e-5) for _ in range(3)],
        "omega": omega, "q": [a / qn for a in q], "bias": [rng.uniform(-1e5, 1e5) for _ in range(3)],
    }


def case_toml(c):
    return f'''[satellite]
tle = """{c["tle"]}"""
[session]
t1 = "{c["t1"]}"
span_min = {c["span_min"]!r}
steps_s = [{c["step_s"]!r}]
gaps = {c["gaps"]}
seed = {c["seed"]}
[truth]
lambda = {c["lambda"]!r}
mu = {c["mu"]!r}
gamma = {c["gamma"]!r}
alpha = {c["alpha"]!r}
beta = {c["beta"]!r}
p1 = {c["p"][0]!r}
p2 = {c["p"][1]!r}
p3 = {c["p"][2]!r}
omega_rad_s = {c["omega"]!r}
quaternion = {c["q"]!r}
[noise]
sigma_nT = {c["sigma_nT"]!r}
bias_nT = {c["bias"]!r}
'''


def fit(magrec, session, out, initial=None):
    command = [magrec, "--quiet", "fit", "--no-plot", "--tle", session / "satellite.tle",
               "--measurements", session / "measurements.csv", "--out", out]
    if initial:
        command += ["--initial", initial]
    start = time.time()
    result = subprocess.run(command, capture_output=True, text=True)
    wall = time.time() - start
    if result.returncode not in (0, 1):
        return None, wall, result.stderr.strip().splitlines()[-1] if result.stderr else f"exit {result.returncode}"
    return json.loads((out / "report.json").read_text()), wall, ""


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--magrec", default=str(ROOT / "build" / "bin" / "magrec"))
    parser.add_argument("--sessions", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--max-samples", type=int, default=12000)
    parser.add_argument("--out", default=str(ROOT / "build" / "sweep"))
    args = parser.parse_args()
    rng = random.Random(args.seed)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    print(f"{'#':>3} {'incl':>5} {'deg/s':>8} {'span min':>8} {'step s':>7} {'N':>6} {'noise':>6} "
          f"{'gaps':>4} {'Phi ratio-1':>12} {'max|z|':>7} {'blind s':>8}  result")
    for k in range(args.sessions):
        c = random_case(rng, args.max_samples)
        work = out / f"s{k:03d}"
        work.mkdir(exist_ok=True)
        (work / "case.toml").write_text(case_toml(c))
        sim = subprocess.run([args.magrec, "--quiet", "simulate", "--config", work / "case.toml", "--out",
                              work / "session"], capture_output=True, text=True)
        if sim.returncode != 0:
            print(f"{k:>3} simulate failed: {sim.stderr.strip()}")
            continue
        truth = json.loads((work / "session" / "truth.json").read_text())
        ref, _, ref_err = fit(args.magrec, work / "session", work / "from-truth", work / "session" / "truth.json")
        blind, wall, blind_err = fit(args.magrec, work / "session", work / "blind")
        row = {"case": c, "N": truth["N"], "blind_wall_s": wall}
        if ref is None or blind is None:
            row["result"] = f"error: {ref_err or blind_err}"
        else:
            ratio = blind["sigma_nT"] ** 2 / ref["sigma_nT"] ** 2 - 1  # same N and k: Phi ratio
            zs = []
            for p in PARAMETERS:
                t = truth["parameters"][p]["value"]
                e = blind["parameters"][p]
                if e["sigma"]:
                    zs.append(abs(e["value"] - t) / e["sigma"])
            max_z = max(zs) if zs else float("nan")
            ok = ratio <= 1e-3 and max_z <= 4.0
            row.update({"phi_ratio_minus_1": ratio, "max_z": max_z, "result": "recovered" if ok else "MISSED",
                        "blind_sigma_nT": blind["sigma_nT"], "truth_sigma_nT": ref["sigma_nT"]})
        rows.append(row)
        print(f"{k:>3} {c['inclination']:>5} {c['rate_deg_s']:>8.3g} {c['span_min']:>8.1f} {c['step_s']:>7.3g} "
              f"{row['N']:>6} {c['sigma_nT']:>6.0f} {c['gaps']:>4} {row.get('phi_ratio_minus_1', float('nan')):>12.2e} "
              f"{row.get('max_z', float('nan')):>7.2f} {wall:>8.1f}  {row['result']}", flush=True)
    recovered = sum(1 for r in rows if r["result"] == "recovered")
    print(f"\nrecovered {recovered} of {len(rows)} sessions from no prior (seed {args.seed})")
    (out / "sweep.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
