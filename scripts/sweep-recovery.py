#!/usr/bin/python3
"""Blind-recovery sweep through the command line (`make sweep`): random sessions across the range
issue 5 asks for, each simulated with `magrec simulate`, reconstructed by `magrec fit` from no
prior (the global search) with each of the --fit-seeds (`magrec fit --seed`) and, for reference,
by `magrec fit --initial truth.json`.

Each blind fit is classified (issue 13):
  found        exit 0, Phi within 0.1 % of the truth-started fit's (sigma^2 ratio; same N and k)
               and every parameter within 4 formal sigma of the truth (the recovery suite's
               criterion);
  flagged      exit 4 (suspect) or exit 1 (not converged): a solution written, not as a success;
  silent miss  exit 0 and not found: a wrong answer reported as a success;
  error        any other exit code (or the --fit-timeout), counted apart.
Ranges: rate 0.01-100 deg/s (log-uniform), span 10 min - 12 h, sampling 0.1-60 s but at most
--max-samples samples (the step is raised to fit), at least --min-samples (the step is lowered:
with the default 100, 300 components for 18 unknowns; 16 samples for 18 unknowns, which the draw
once gave, do not determine the motion) and at least 8 samples per turn where the rate allows, noise 10-1000 nT, 0-2 gaps, inclinations 51.6, 64.9, 97.5 deg, random physical lambda, mu,
dipole, misalignment (< 0.2 rad), attitude and rotation axis, hard-iron bias up to 1e5 nT. The
sessions depend on --seed alone (session k of `--seed 1` is the same for any --sessions).

Prints one row per session (as the sessions finish, --jobs at a time; each fit's wall and CPU
time, the latter the child's own, since a shared machine's wall time says little), a summary line per fit seed
with the three counts and how many of the sessions whose truth-started fit has every |z| <= 4
(the only ones a blind fit can pass as found) were found, and writes OUT/sweep.json ({"sessions": [...], "summary": {...}}). Exit 0
always (a measurement, not a test): the recovery suite in tests/recovery and the trust cases in
tests/trust are the tests.

Usage: scripts/sweep-recovery.py [--magrec build/bin/magrec] [--sessions 40] [--seed 1]
                                 [--fit-seeds 1,2] [--jobs 1] [--threads N] [--out DIR]
                                 [--fit-arg=--search-budget=60 ...] [--fit-timeout S]
"""
import argparse
import concurrent.futures
import json
import math
import os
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


def random_case(rng, min_samples, max_samples):
    inclination = rng.choice(sorted(TLES))
    line1, line2, epoch = TLES[inclination]
    rate = 10 ** rng.uniform(-2, 2)
    span_min = 10 ** rng.uniform(math.log10(10), math.log10(720))
    step = 10 ** rng.uniform(-1, math.log10(60))
    step = max(step, span_min * 60 / max_samples)
    step = min(step, span_min * 60 / min_samples)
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


def run_timed(command, log_stem, timeout):
    """Runs command with stdout/stderr to log_stem.out/.err; returns (exit code or None on
    timeout, wall s, CPU s of that child alone: the wall time of a loaded machine says little)."""
    start = time.time()
    with open(f"{log_stem}.out", "w") as out, open(f"{log_stem}.err", "w") as err:
        child = subprocess.Popen([str(c) for c in command], stdout=out, stderr=err)
        while True:
            pid, status, usage = os.wait4(child.pid, os.WNOHANG)
            if pid:
                break
            if timeout and time.time() - start > timeout:
                child.kill()
                _, status, usage = os.wait4(child.pid, 0)
                child.returncode = -9
                return None, time.time() - start, usage.ru_utime + usage.ru_stime
            time.sleep(0.05)
    child.returncode = os.waitstatus_to_exitcode(status)
    return child.returncode, time.time() - start, usage.ru_utime + usage.ru_stime


def fit(magrec, session, out, extra, threads, timeout):
    """Runs one fit; returns (exit code, report or None, wall s, CPU s, last stderr line)."""
    command = [magrec, "--quiet", "fit", "--no-plot", "--threads", str(threads), "--tle", session / "satellite.tle",
               "--measurements", session / "measurements.csv", "--out", out, *extra]
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.json").unlink(missing_ok=True)
    code, wall, cpu = run_timed(command, out / "fit", timeout)
    if code is None:
        return None, None, wall, cpu, f"timeout after {timeout} s"
    report = None
    if code in (0, 1, 4) and (out / "report.json").exists():
        report = json.loads((out / "report.json").read_text())
    err = (out / "fit.err").read_text().strip()
    return code, report, wall, cpu, err.splitlines()[-1] if err else ""


def classify(code, blind, reference, truth):
    """found / flagged / silent miss / error, with the sigma^2 ratio - 1 and the worst |z|."""
    ratio, max_z = float("nan"), float("nan")
    if blind is not None and reference is not None:
        ratio = blind["sigma_nT"] ** 2 / reference["sigma_nT"] ** 2 - 1  # same N and k: Phi ratio
    if blind is not None:
        zs = []
        for p in PARAMETERS:
            estimate = blind["parameters"][p]
            if estimate.get("sigma"):
                zs.append(abs(estimate["value"] - truth["parameters"][p]["value"]) / estimate["sigma"])
        max_z = max(zs) if zs else float("nan")
    if code in (1, 4):
        return "flagged", ratio, max_z
    if code != 0 or blind is None:
        return "error", ratio, max_z
    if reference is None:
        return "error", ratio, max_z
    return ("found" if ratio <= 1e-3 and max_z <= 4.0 else "silent miss"), ratio, max_z


def findable_session(row):
    """Whether the truth-started fit of a session has every |z| <= 4: where it has not, the data's
    own minimum fails the "found" test and no blind fit can pass it."""
    z = row["truth_start"]["max_z"]
    return z == z and z <= 4.0


def run_session(args, k, c):
    work = pathlib.Path(args.out) / f"s{k:03d}"
    work.mkdir(parents=True, exist_ok=True)
    (work / "case.toml").write_text(case_toml(c))
    sim = subprocess.run([args.magrec, "--quiet", "simulate", "--config", str(work / "case.toml"), "--out",
                          str(work / "session")], capture_output=True, text=True)
    row = {"session": k, "case": c}
    if sim.returncode != 0:
        row["error"] = f"simulate failed: {sim.stderr.strip()}"
        return row
    truth = json.loads((work / "session" / "truth.json").read_text())
    row["N"] = truth["N"]
    ref_code, reference, ref_wall, ref_cpu, ref_err = fit(args.magrec, work / "session", work / "from-truth",
                                                 ["--initial", work / "session" / "truth.json", *args.fit_arg],
                                                 args.threads, args.fit_timeout)
    # The truth-started fit's own worst |z|: above 4, even the global minimum fails the 4-sigma test
    # (data-starved sessions), so a "silent miss" there is one of the formal sigmas, not the search.
    _, _, ref_max_z = classify(ref_code, reference, reference, truth)
    row["truth_start"] = {"exit": ref_code, "wall_s": ref_wall, "cpu_s": ref_cpu, "max_z": ref_max_z,
                          "sigma_nT": reference["sigma_nT"] if reference else None, "message": ref_err}
    row["blind"] = {}
    for seed in args.fit_seeds:
        code, blind, wall, cpu, err = fit(args.magrec, work / "session", work / f"blind-seed{seed}",
                                     ["--seed", str(seed), *args.fit_arg], args.threads, args.fit_timeout)
        outcome, ratio, max_z = classify(code, blind, reference, truth)
        row["blind"][str(seed)] = {
            "exit": code, "result": outcome, "wall_s": wall, "cpu_s": cpu, "phi_ratio_minus_1": ratio, "max_z": max_z,
            "sigma_nT": blind["sigma_nT"] if blind else None, "message": err,
            "verdict": blind.get("diagnostics", {}).get("verdict") if blind else None}
    return row


def print_row(row, seeds):
    c = row["case"]
    ref_z = row.get("truth_start", {}).get("max_z", float("nan"))
    head = (f"{row['session']:>3} {c['inclination']:>5} {c['rate_deg_s']:>8.3g} {c['span_min']:>8.1f} "
            f"{c['step_s']:>7.3g} {row.get('N', 0):>6} {c['sigma_nT']:>6.0f} {c['gaps']:>4} {ref_z:>6.2f}")
    if "error" in row:
        print(f"{head}  {row['error']}", flush=True)
        return
    cells = []
    for seed in seeds:
        b = row["blind"][str(seed)]
        cells.append(f"{b['phi_ratio_minus_1']:>10.2e} {b['max_z']:>6.2f} {b['wall_s']:>6.1f} {b['cpu_s']:>6.1f} "
                     f"{str(b['exit']):>4} "
                     f"{b['result']:<11}")
    print(f"{head} " + " | ".join(cells), flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--magrec", default=str(ROOT / "build" / "bin" / "magrec"))
    parser.add_argument("--sessions", type=int, default=40)
    parser.add_argument("--seed", type=int, default=1, help="seed of the random sessions")
    parser.add_argument("--fit-seeds", default="1,2", help="comma-separated `magrec fit --seed` values (default 1,2)")
    parser.add_argument("--jobs", type=int, default=1, help="sessions run side by side")
    parser.add_argument("--threads", type=int, default=None,
                        help="magrec fit --threads (default: the cores divided by --jobs, at least 1)")
    parser.add_argument("--fit-arg", action="append", default=[],
                        help="extra option for every fit, e.g. --fit-arg=--search-budget=60 (repeatable)")
    parser.add_argument("--fit-timeout", type=float, default=0.0, help="seconds per fit, 0 = none")
    parser.add_argument("--min-samples", type=int, default=100,
                        help="the step is lowered to give at least this many samples (default 100)")
    parser.add_argument("--max-samples", type=int, default=12000)
    parser.add_argument("--out", default=str(ROOT / "build" / "sweep"))
    args = parser.parse_args()
    args.fit_seeds = [int(s) for s in args.fit_seeds.split(",") if s.strip()]
    if args.threads is None:
        args.threads = max(1, (os.cpu_count() or 1) // max(1, args.jobs))
    rng = random.Random(args.seed)
    cases = [random_case(rng, args.min_samples, args.max_samples) for _ in range(args.sessions)]
    pathlib.Path(args.out).mkdir(parents=True, exist_ok=True)
    per_seed = " | ".join(f"{'Phi r-1':>10} {'max|z|':>6} {'wall s':>6} {'CPU s':>6} {'exit':>4} {'seed ' + str(s):<11}"
                          for s in args.fit_seeds)
    print(f"{'#':>3} {'incl':>5} {'deg/s':>8} {'span min':>8} {'step s':>7} {'N':>6} {'noise':>6} {'gaps':>4} {'z ref':>6} {per_seed}",
          flush=True)
    start = time.time()
    rows = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = [pool.submit(run_session, args, k, c) for k, c in enumerate(cases)]
        for future in concurrent.futures.as_completed(futures):
            row = future.result()
            rows.append(row)
            print_row(row, args.fit_seeds)
    rows.sort(key=lambda r: r["session"])
    summary = {}
    print()
    for seed in args.fit_seeds:
        counts = {"found": 0, "flagged": 0, "silent miss": 0, "error": 0}
        for r in rows:
            counts[r["blind"][str(seed)]["result"] if "blind" in r else "error"] += 1
        summary[str(seed)] = counts
        misses = [f"s{r['session']:03d}" for r in rows if "blind" in r and r["blind"][str(seed)]["result"] == "silent miss"]
        print(f"fit seed {seed}: found {counts['found']}, flagged {counts['flagged']}, silent miss {counts['silent miss']}"
              f", error {counts['error']} of {len(rows)} sessions (session seed {args.seed})"
              + (f"; silent misses: {' '.join(misses)}" if misses else ""))
        # Sessions that no fit can pass as "found": the truth-started fit itself has a |z| > 4 (too
        # few data, or the data's minimum is not the truth's).
        findable = [r for r in rows if "blind" in r and findable_session(r)]
        found_there = sum(1 for r in findable if r["blind"][str(seed)]["result"] == "found")
        summary[str(seed)]["findable"] = len(findable)
        unfindable = [f"s{r['session']:03d}" for r in rows if "blind" in r and not findable_session(r)]
        print(f"  found {found_there} of the {len(findable)} sessions whose truth-started fit has every |z| <= 4"
              + (f" (not: {' '.join(unfindable)})" if unfindable else ""))
    wall = time.time() - start
    cpu = sum(r["truth_start"]["cpu_s"] + sum(b["cpu_s"] for b in r["blind"].values()) for r in rows if "blind" in r)
    print(f"{wall:.0f} s wall, {cpu:.0f} s CPU in the fits, {args.jobs} job(s) x {args.threads} thread(s)")
    (pathlib.Path(args.out) / "sweep.json").write_text(json.dumps(
        {"session_seed": args.seed, "fit_seeds": args.fit_seeds, "wall_s": wall, "summary": summary, "sessions": rows},
        indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
