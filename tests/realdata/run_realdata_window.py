#!/usr/bin/python3
"""A blind fit of a window of REAL telemetry (examples/suchai3-2023-09-04, SUCHAI-3) through the
command line, checked against what the data themselves and an independent sensor say (issue 14):

  - exit 0 and diagnostics.verdict "good" (or, with --expect-verdict suspect, exit 4 and that
    verdict: a window whose residuals are measurably above the noise must say so);
  - residual sigma <= --max-sigma-nT (issue 14: 500 nT on a 30-min part) and within
    --max-ratio of the noise the diagnostics measure from the data (second differences);
  - the reconstructed omega within --max-gyro-rms-deg-s RMS of the onboard gyro on every device
    axis (report.json gyro_check: the gyro is not in the fit, a constant gyro bias is removed);
  - lambda, mu physical (positive moments, the triangle inequality);
  - every search round's log in report.json holds its continuation steps, and with
    --expect-step-rejection the last round's shows a step undone (docs/estimation.md section 4).

There is no attitude truth for real data: the gyro and the measured noise are the references.
Usage: run_realdata_window.py --magrec build/bin/magrec --work DIR [--threads 1] -- FIT OPTIONS...
Prints the figures; exit 0 when every check holds, 1 otherwise.
"""
import argparse
import json
import pathlib
import shutil
import subprocess
import sys
import time

EXAMPLE = pathlib.Path(__file__).resolve().parents[2] / "examples" / "suchai3-2023-09-04"


def physical(lam, mu):
    """lambda = I1/I3, mu = (I2 - I3)/I1 (docs/model.md): with I3 = 1 the moments I1 = lambda and
    I2 = 1 + lambda mu must be positive and each at most the sum of the other two."""
    i1, i2, i3 = lam, 1.0 + lam * mu, 1.0
    return min(i1, i2, i3) > 0 and i1 <= i2 + i3 and i2 <= i1 + i3 and i3 <= i1 + i2


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--magrec", required=True)
    parser.add_argument("--work", required=True, type=pathlib.Path)
    parser.add_argument("--threads", default="1")
    parser.add_argument("--max-sigma-nT", type=float, default=500.0)
    parser.add_argument("--max-ratio", type=float, default=1.5)
    parser.add_argument("--expect-verdict", choices=["good", "suspect"], default="good")
    parser.add_argument("--max-gyro-rms-deg-s", type=float, default=0.5)
    parser.add_argument("--expect-step-rejection", action="store_true",
                        help="the last search round's log must show a continuation step undone")
    parser.add_argument("fit_options", nargs=argparse.REMAINDER)
    args = parser.parse_args()
    options = [o for o in args.fit_options if o != "--"]
    shutil.rmtree(args.work, ignore_errors=True)
    args.work.mkdir(parents=True)
    command = [args.magrec, "fit", "--config", str(EXAMPLE / "FIT.toml"),
               "--tle", str(EXAMPLE / "suchai3_tle_2023-08-29_2023-09-10.txt"),
               "--measurements", str(EXAMPLE / "suchai3_20230904_mag_gyro_1hz.csv"),
               "--threads", args.threads, "--no-plot", "--quiet", "--out", str(args.work)] + options
    start = time.monotonic()
    proc = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.monotonic() - start
    print("$ " + " ".join(command))
    print("exit %d after %.1f s" % (proc.returncode, wall))
    if proc.stderr.strip():
        print(proc.stderr.strip())
    report_path = args.work / "report.json"
    if not report_path.exists():
        print("FAIL: no report.json")
        return 1
    report = json.loads(report_path.read_text())
    d = report["diagnostics"]
    gyro = report.get("gyro_check") or {}
    lam, mu = report["parameters"]["lambda"]["value"], report["parameters"]["mu"]["value"]
    noise = d["noise_nT"]["value"]
    rms = gyro.get("rms_deg_s") or [float("nan")] * 3
    print("sigma %.1f nT, noise from the data %.1f nT (ratio %.2f), verdict %s" %
          (report["sigma_nT"], noise, report["sigma_nT"] / noise, d["verdict"]))
    bias = gyro.get("bias_deg_s") or [float("nan")] * 3
    print("omega - gyro RMS (%.3f, %.3f, %.3f) deg/s per device axis after a gyro bias of (%.3f, %.3f, %.3f) deg/s"
          % (tuple(rms) + tuple(bias)))
    print("lambda %.6g, mu %.6g" % (lam, mu))
    failures = []
    rounds = (report.get("search") or {}).get("rounds") or []
    for r in rounds:
        steps = [line for line in r.get("log", []) if line.startswith("step ")]
        print("search round %d: sigma %.1f nT, %s, %d log lines, %d steps with a step undone" %
              (r["round"], r["sigma_nT"], r["verdict"], len(r.get("log", [])),
               sum("retreated to a shorter step" in line for line in steps)))
        if not steps:
            failures.append("search round %d: no continuation steps in its log" % r["round"])
    if args.expect_step_rejection and not any("retreated to a shorter step" in line
                                              for line in (rounds[-1].get("log", []) if rounds else [])):
        failures.append("no step rejection in the last search round's log")
    expected_exit = 0 if args.expect_verdict == "good" else 4
    if proc.returncode != expected_exit:
        failures.append("exit %d, not %d" % (proc.returncode, expected_exit))
    if d["verdict"] != args.expect_verdict:
        failures.append("verdict %s, not %s: %s" % (d["verdict"], args.expect_verdict, d.get("reason")))
    if not report["sigma_nT"] <= args.max_sigma_nT:
        failures.append("sigma %.1f nT > %.0f nT" % (report["sigma_nT"], args.max_sigma_nT))
    if not report["sigma_nT"] <= args.max_ratio * noise:
        failures.append("sigma / noise %.2f > %.2f" % (report["sigma_nT"] / noise, args.max_ratio))
    for axis, value in enumerate(rms, start=1):
        if not value <= args.max_gyro_rms_deg_s:
            failures.append("omega - gyro RMS on axis %d: %.3f deg/s > %.2f" % (axis, value, args.max_gyro_rms_deg_s))
    if not physical(lam, mu):
        failures.append("lambda %.6g, mu %.6g not physical" % (lam, mu))
    for f in failures:
        print("FAIL: " + f)
    print("PASS" if not failures else "FAILED")
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
