#!/usr/bin/python3
"""Trust case of issue 13 through the command line: simulate the session of CASE_DIR/case.toml,
fit it blind (`magrec fit`, no prior) and from the truth (`magrec fit --initial truth.json`, the
reference), and classify the blind fit:

  found        exit 0, sigma^2 within 0.1 % of the truth-started fit's (the recovery suite's Phi
               criterion; sigma^2 = Phi/(3N - k), so it also holds when N differs by rejected
               samples) and every parameter lambda, mu, gamma, alpha, beta, p1-p3 within 4 formal
               sigma of the truth;
  flagged      exit 4 (suspect) or exit 1 (not converged): a solution written, but not as a success;
  silent miss  exit 0 and not found: a wrong answer reported as a success.

The case passes when its outcome is one the case accepts (CASE_DIR/expect.toml, `accept`, default
found or flagged) for every blind fit (`seeds`: the `magrec fit --seed` values, default [1])
and the case's extra demands hold (`max_iterations`: the blind fit converged
within that many iterations; `corrupt`: rows of measurements.csv replaced before fitting, then
`expect_exit = 2` wants that exit code with the file and line in the message, otherwise the blind
fit must list those lines in report.json "diagnostics.rejected" and be found; `search_rounds`:
the blind fits' --search-rounds in place of the harness's).
CASE_DIR/fit.toml, when present, is passed to both fits as `--config` (e.g. a --from/--to window).

Usage: run_trust_case.py --magrec build/bin/magrec --case tests/data/trust/NAME --work DIR
                         [--threads 1] [--seed 1]
Prints one line per fit and the outcome; exit 0 when the case passes, 1 when it fails.
"""
import argparse
import datetime
import json
import math
import pathlib
import re
import resource
import shutil
import subprocess
import sys
import time
import tomllib

PARAMETERS = ["lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3"]


def quaternion_angle_deg(a, b):
    dot = abs(sum(x * y for x, y in zip(a, b))) / math.sqrt(sum(x * x for x in a) * sum(y * y for y in b))
    return 2.0 * math.degrees(math.acos(min(1.0, dot)))


def attitude_error_deg(truth, report):
    """Angle between the fitted and the true attitude at the fit's t1 (the truth's sample there)."""
    states = truth.get("states", {})
    if not states.get("t_s"):
        return float("nan")
    def parse(text):
        return datetime.datetime.fromisoformat(text.replace("Z", "+00:00"))
    dt_s = (parse(report["initial_state"]["t1"]) - parse(truth["t1"])).total_seconds()
    k = min(range(len(states["t_s"])), key=lambda i: abs(states["t_s"][i] - dt_s))
    if abs(states["t_s"][k] - dt_s) > 1e-3:
        return float("nan")
    return quaternion_angle_deg(states["quaternion"][k], report["initial_state"]["quaternion"])


last_cpu_s = 0.0


def cpu_seconds():
    """CPU time (user + system) of the finished child processes: the wall time of a loaded machine
    says little, this does."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_fit(magrec, session, measurements, out, extra, threads):
    command = [magrec, "--quiet", "fit", "--no-plot", "--threads", str(threads), "--tle", session / "satellite.tle",
               "--measurements", measurements, "--out", out, *extra]
    shutil.rmtree(out, ignore_errors=True)
    cpu_before = cpu_seconds()
    start = time.time()
    result = subprocess.run([str(c) for c in command], capture_output=True, text=True)
    wall = time.time() - start
    global last_cpu_s
    last_cpu_s = cpu_seconds() - cpu_before
    report = None
    if result.returncode in (0, 1, 4) and (out / "report.json").exists():
        report = json.loads((out / "report.json").read_text())
    return result.returncode, report, wall, result.stderr.strip()


def corrupt_rows(source, target, corrupt, drop_target=None):
    """Writes `target` with the rows (1-based file lines) of `corrupt` replaced; and, when
    drop_target is given, a copy of the source with those rows deleted (the reference's data)."""
    lines = source.read_text().splitlines(keepends=True)
    replaced = {int(c["line"]): c["h_nT"] for c in corrupt}
    out, clean = [], []
    for number, line in enumerate(lines, start=1):
        if number in replaced:
            time_text = line.split(",")[0]
            out.append(",".join([time_text] + [repr(float(v)) if v != 0 else "0" for v in replaced[number]]) + "\n")
        else:
            out.append(line)
            clean.append(line)
    target.write_text("".join(out))
    if drop_target is not None:
        drop_target.write_text("".join(clean))


def classify(code, blind, reference, truth):
    """Returns (outcome, sigma2_ratio_minus_1, max_z)."""
    if code in (1, 4):
        outcome = "flagged"
    elif code != 0 or blind is None:
        return f"error (exit {code})", float("nan"), float("nan")
    else:
        outcome = None
    ratio = float("nan")
    if blind is not None and reference is not None:
        ratio = blind["sigma_nT"] ** 2 / reference["sigma_nT"] ** 2 - 1.0
    zs = []
    for p in PARAMETERS:
        estimate = blind["parameters"][p] if blind is not None else None
        if estimate and estimate.get("sigma"):
            zs.append(abs(estimate["value"] - truth["parameters"][p]["value"]) / estimate["sigma"])
    max_z = max(zs) if zs else float("nan")
    if outcome is None:
        outcome = "found" if ratio <= 1e-3 and max_z <= 4.0 else "silent miss"
    return outcome, ratio, max_z


def residual_lag1(out):
    """Lag-1 autocorrelation of each axis's residuals in motion.csv (the issue's symptom: 0.98-0.99
    for the wrong minima, about 0 for a good fit)."""
    path = out / "motion.csv"
    if not path.exists():
        return None
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    columns = [header.index(f"res{k}") for k in (1, 2, 3)]
    rows = [line.split(",") for line in lines[1:] if line and not line.startswith("#")]
    result = []
    for c in columns:
        r = [float(row[c]) for row in rows]
        mean = sum(r) / len(r)
        d = [x - mean for x in r]
        den = sum(x * x for x in d)
        result.append(sum(a * b for a, b in zip(d, d[1:])) / den if den > 0 else float("nan"))
    return result


def describe(name, code, report, wall, truth, out=None):
    if report is None:
        return f"{name}: exit {code}, {wall:.1f} s wall ({last_cpu_s:.1f} s CPU), no report"
    p = report["parameters"]
    lag1 = residual_lag1(out) if out is not None else None
    return (f"{name}: exit {code}, {wall:.1f} s wall ({last_cpu_s:.1f} s CPU), sigma {report['sigma_nT']:.1f} nT, "
            f"{report['iterations']} iterations, attitude error {attitude_error_deg(truth, report):.1f} deg, "
            f"lambda {p['lambda']['value']:.4f} (truth {truth['parameters']['lambda']['value']:.4f}), "
            f"mu {p['mu']['value']:.4f} (truth {truth['parameters']['mu']['value']:.4f})"
            + (", residual lag-1 autocorrelation " + ", ".join(f"{a:.2f}" for a in lag1) if lag1 else "")
            + (f", verdict {report['diagnostics'].get('verdict')}" if "diagnostics" in report else ""))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--magrec", required=True)
    parser.add_argument("--case", required=True, type=pathlib.Path)
    parser.add_argument("--work", required=True, type=pathlib.Path)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--search-rounds", type=int, default=None,
                        help="magrec fit --search-rounds of the blind fits (bounds the escalation's cost)")
    parser.add_argument("--seed", type=int, default=None,
                        help="magrec fit --seed of the blind fit (default: expect.toml's seeds, or 1)")
    args = parser.parse_args()
    expect = tomllib.loads((args.case / "expect.toml").read_text()) if (args.case / "expect.toml").exists() else {}
    accept = expect.get("accept", ["found", "flagged"])
    fit_config = ["--config", args.case / "fit.toml"] if (args.case / "fit.toml").exists() else []
    seeds = [args.seed] if args.seed is not None else expect.get("seeds", [1])

    args.work.mkdir(parents=True, exist_ok=True)
    session = args.work / "session"
    start = time.time()
    sim = subprocess.run([args.magrec, "--quiet", "simulate", "--config", str(args.case / "case.toml"),
                          "--out", str(session)], capture_output=True, text=True)
    if sim.returncode != 0:
        print(f"simulate failed (exit {sim.returncode}): {sim.stderr.strip()}")
        return 1
    print(f"simulate: {time.time() - start:.1f} s wall")
    truth = json.loads((session / "truth.json").read_text())
    measurements = session / "measurements.csv"
    reference_data = measurements
    corrupt = expect.get("corrupt", [])
    if corrupt:
        reference_data = session / "measurements-without-corrupted-rows.csv"
        corrupted = session / "measurements-corrupted.csv"
        corrupt_rows(measurements, corrupted, corrupt, reference_data)
        measurements = corrupted

    failures = []
    if expect.get("expect_exit") is not None:
        code, report, wall, err = run_fit(args.magrec, session, measurements, args.work / "blind",
                                          fit_config + ["--seed", str(seeds[0])], args.threads)
        print(f"blind: exit {code}, {wall:.1f} s wall ({last_cpu_s:.1f} s CPU); stderr ({len(err.splitlines())} lines), "
              f"last: {err.splitlines()[-1] if err else '(none)'}")
        if code != expect["expect_exit"]:
            failures.append(f"exit {code}, expected {expect['expect_exit']}")
        for c in corrupt:
            where = f"{measurements.name}:{c['line']}"
            if where not in err:
                failures.append(f"the message does not name {where}")
        # A solver's glog line, e.g. "E20261215 00:42:29.738651 12040 trust_region_minimizer.cc:71] ...".
        if re.search(r"^[IWEF]\d{8} ", err, re.MULTILINE) or re.search(r"\.cc:\d+\]", err) or "ceres" in err.lower():
            failures.append("solver log output on stderr")
        print("outcome: " + ("as expected" if not failures else "FAILED: " + "; ".join(failures)))
        return 0 if not failures else 1

    ref_code, reference, ref_wall, ref_err = run_fit(args.magrec, session, reference_data, args.work / "from-truth",
                                                     fit_config + ["--initial", session / "truth.json"], args.threads)
    print(describe("from truth", ref_code, reference, ref_wall, truth, args.work / "from-truth"))
    if reference is None:
        failures.append(f"the truth-started fit failed: exit {ref_code}: {ref_err[-300:]}")
    limit = expect.get("max_iterations")
    if limit is not None and reference is not None and (not reference["converged"] or reference["iterations"] > limit):
        failures.append(f"truth-started fit: converged {reference['converged']} after {reference['iterations']} "
                        f"iterations (wanted converged within {limit})")
    for seed in seeds:
        name = f"blind --seed {seed}"
        search_rounds = expect.get("search_rounds", args.search_rounds)
        rounds = ["--search-rounds", str(search_rounds)] if search_rounds else []
        code, blind, wall, err = run_fit(args.magrec, session, measurements, args.work / f"blind-seed{seed}",
                                         fit_config + ["--seed", str(seed)] + rounds, args.threads)
        print(describe(name, code, blind, wall, truth, args.work / f"blind-seed{seed}"))
        if blind is None and err:
            print(f"{name} stderr: {err[-300:]}")
        outcome, ratio, max_z = classify(code, blind, reference, truth)
        print(f"{name}: outcome {outcome} (sigma^2 ratio - 1 = {ratio:.2e}, max |z| = {max_z:.2f}; "
              f"accepted: {', '.join(accept)})")
        if outcome not in accept:
            failures.append(f"{name}: outcome {outcome}, accepted: {', '.join(accept)}")
        if limit is not None and blind is not None and (not blind["converged"] or blind["iterations"] > limit):
            failures.append(f"{name}: converged {blind['converged']} after {blind['iterations']} iterations "
                            f"(wanted converged within {limit})")
        if corrupt and blind is not None:
            diagnostics = blind.get("diagnostics", {})
            listed = {int(r.get("line", -1)) for r in diagnostics.get("rejected", [])}
            for c in corrupt:
                if int(c["line"]) not in listed:
                    failures.append(f"{name}: line {c['line']} ({c['h_nT']}) is not in report.json diagnostics.rejected")
            if (diagnostics.get("samples_rejected") or 0) < len(corrupt):
                failures.append(f"{name}: diagnostics.samples_rejected = {diagnostics.get('samples_rejected')}, "
                                f"expected >= {len(corrupt)}")
    for f in failures:
        print(f"FAILED: {f}")
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
