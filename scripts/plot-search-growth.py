#!/usr/bin/python3
"""plot-search-growth.py: how the global search's wall time grows with the session's length and
rate (issue 18 item 2). A measurement for docs/performance.md, not a test: nothing is asserted.

Runs bench/magrec_bench's BM_GlobalSearchGrowth (sessions simulated at 1 s: 1, 2, 4, 8 h at
30 deg/s; 1, 10, 30, 100 deg/s over 2 h; 2 threads), or reads its JSON output, and writes a
figure of wall time against N and against the rate, with each session marked found
(Φ_search / Φ_truth-started fit ≤ 1 + 1e-6) or missed, and a table on standard output.

Usage:
  scripts/plot-search-growth.py [--bench build/bench/magrec_bench] [--json FILE] [--out PNG]
--json FILE  reads FILE if it exists, else runs the benchmark and writes its output there.
"""

import argparse
import json
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load_runs(bench, json_path):
    if not (json_path and os.path.exists(json_path)):
        out = json_path or "/tmp/magrec-search-growth.json"
        load = os.getloadavg()[0]
        print(f"running {bench} (load average {load:.2f}) ...", file=sys.stderr)
        subprocess.run([bench, "--benchmark_filter=BM_GlobalSearchGrowth", "--benchmark_format=json",
                        f"--benchmark_out={out}", "--benchmark_out_format=json"],
                       check=True, stdout=subprocess.DEVNULL)
        json_path = out
    with open(json_path, encoding="utf-8") as f:
        data = json.load(f)
    runs = []
    for b in data["benchmarks"]:
        if not b["name"].startswith("BM_GlobalSearchGrowth"):
            continue
        scale = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}[b["time_unit"]]
        runs.append({"hours": b["hours"], "rate": b["rate_deg_s"], "N": int(b["N"]),
                     "wall_s": b["real_time"] * scale, "cpu_main_s": b["cpu_time"] * scale,
                     "phi_ratio": b["phi_over_truth_fit"]})
    return data.get("context", {}), runs


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bench", default="build/bench/magrec_bench")
    ap.add_argument("--json")
    ap.add_argument("--out", default="docs/images/search-growth.png")
    args = ap.parse_args()
    context, runs = load_runs(args.bench, args.json)
    if not runs:
        sys.exit("no BM_GlobalSearchGrowth results")
    print(f"machine: {context.get('num_cpus', '?')} CPUs at {context.get('mhz_per_cpu', '?')} MHz, "
          f"load average at start {context.get('load_avg', ['?'])[0]}, {context.get('date', '')}")
    print("| hours | deg/s | N | wall [s] | main-thread CPU [s] | Φ / Φ_truth fit |")
    print("|---|---|---|---|---|---|")
    for r in sorted(runs, key=lambda r: (r["rate"], r["hours"])):
        print(f"| {r['hours']:g} | {r['rate']:g} | {r['N']} | {r['wall_s']:.1f} | {r['cpu_main_s']:.1f} "
              f"| {r['phi_ratio']:.6f} |")

    fig, (ax_n, ax_rate) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    found = lambda r: r["phi_ratio"] <= 1.0 + 1e-6  # noqa: E731
    for ax, sweep, key, label in ((ax_n, [r for r in runs if r["rate"] == 30], "N", "samples N (1-s sampling)"),
                                  (ax_rate, [r for r in runs if r["hours"] == 2], "rate",
                                   "rotation rate [deg/s] (2 h at 1 s)")):
        sweep.sort(key=lambda r: r[key])
        xs = [r[key] for r in sweep]
        ax.plot(xs, [r["wall_s"] for r in sweep], "-", color="0.6")
        for r in sweep:
            ax.plot(r[key], r["wall_s"], "o" if found(r) else "x", color="C0" if found(r) else "C3", ms=7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("global search wall time [s], 2 threads")
        ax.grid(True, which="both", alpha=0.3)
    ax_n.set_title("length: 1, 2, 4, 8 h at 30 deg/s")
    ax_rate.set_title("rate: 1, 10, 30, 100 deg/s over 2 h")
    # Reference slope N¹ through the shortest session.
    sweep = sorted([r for r in runs if r["rate"] == 30], key=lambda r: r["N"])
    if len(sweep) > 1:
        n0, t0 = sweep[0]["N"], sweep[0]["wall_s"]
        ax_n.plot([n0, sweep[-1]["N"]], [t0, t0 * sweep[-1]["N"] / n0], ":", color="0.3", label="∝ N")
        ax_n.legend(loc="upper left")
    fig.suptitle("magrec global search from no prior (o found: Φ = Φ of the fit from the truth; x missed)",
                 fontsize=10)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
