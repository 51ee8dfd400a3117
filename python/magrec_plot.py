#!/usr/bin/python3
"""magrec_plot.py: the seed's figure of a magrec fit, and the parameter correlation matrix.

Usage:  magrec_plot.py DIR [--out-prefix P] [--dump-series FILE.json]

Reads DIR/report.json and DIR/motion.csv (the formats of DESIGN.md section 4) and writes
P + "fit.png", P + "fit.pdf" and P + "correlation.png" (P defaults to "DIR/"):

* top: the Euler angles psi, theta, phi (deg) of the body frame B relative to the orbit frame Z
  (sequence 3-1-3), the body angular velocity omega_1..3 (deg/s, B frame) and delta (deg, the
  angle between the field and the estimated dipole), against time in minutes from t1;
* bottom left: for each device-frame component i, the measurement minus the bias,
  h_i - Delta_i = h_model_i + res_i - Delta_i (nT), as markers joined by lines, with the model
  curve h_model_i - Delta_i over it (motion.csv's h_model includes the bias Delta);
* bottom right: the residuals res_i = h_i - h_model_i (nT) as markers.

--dump-series FILE.json writes the exact arrays that were plotted (time in minutes, angles,
rates, measured and model curves, residuals, the correlation matrix and its labels), so a test can
compare them with the numbers of report.json and motion.csv (a non-finite value, e.g. an
undefined delta, is written as null). Angle curves are drawn with a line
break where psi or phi wraps through +-180 deg; the dumped arrays are the unbroken values.

Outputs are written atomically (a temporary file in the same directory, then a rename).
Exit codes: 0 done, 2 missing or malformed input (message names file:line), 3 failure while
drawing or writing, 4 matplotlib is not installed.
Runs with /usr/bin/python3 and Debian's python3-matplotlib and python3-numpy; Agg backend.
"""

import argparse
import csv
import datetime
import json
import math
import os
import re
import sys
import tempfile

EXIT_BAD_INPUT = 2
EXIT_FAILURE = 3
EXIT_NO_MATPLOTLIB = 4

MOTION_COLUMNS = ["time", "q0", "q1", "q2", "q3", "omega1", "omega2", "omega3", "psi", "theta", "phi",
                  "delta", "h1_model", "h2_model", "h3_model", "res1", "res2", "res3"]
# Columns where a non-finite value is allowed (delta is undefined when the dipole is zero).
NAN_ALLOWED = {"delta"}

FIGURE_SIZE_IN = (16.0, 10.0)
FIGURE_DPI = 120
CORRELATION_SIZE_IN = (7.5, 6.5)

# Display names of the fitted quantities (report "parameter_order").
PARAMETER_LABELS = {
    "lambda": r"$\lambda$", "mu": r"$\mu$", "gamma": r"$\gamma$", "alpha": r"$\alpha$",
    "beta": r"$\beta$", "p1": r"$p_1$", "p2": r"$p_2$", "p3": r"$p_3$",
    "omega1": r"$\omega_1$", "omega2": r"$\omega_2$", "omega3": r"$\omega_3$",
    "theta1": r"$\vartheta_1$", "theta2": r"$\vartheta_2$", "theta3": r"$\vartheta_3$",
}


class InputProblem(Exception):
    """Missing or malformed input; the message says file:line: what is wrong."""


# ----------------------------------------------------------------------------- input

_ISO_RE = re.compile(r"^(\d{4})-(\d{2})-(\d{2})(?:[T ](\d{2}):(\d{2}):(\d{2})(\.\d+)?)?(Z|[+-]00:?00)?$")
_EPOCH = datetime.date(2000, 1, 1)


def parse_utc(text):
    """(days since 2000-01-01, seconds of day) of an ISO-8601 UTC time (86 400-s days, any
    number of fraction digits). Kept in two parts so that time differences keep full precision."""
    m = _ISO_RE.match(text.strip())
    if m is None:
        raise ValueError("not an ISO-8601 UTC time: %r" % text)
    try:
        days = (datetime.date(int(m.group(1)), int(m.group(2)), int(m.group(3))) - _EPOCH).days
    except ValueError as e:
        raise ValueError("%s: %r" % (e, text))
    hour = int(m.group(4) or 0)
    minute = int(m.group(5) or 0)
    second = int(m.group(6) or 0)
    if hour > 23 or minute > 59 or second > 59:
        raise ValueError("time of day out of range: %r" % text)
    fraction = float("0" + m.group(7)) if m.group(7) else 0.0
    return days, hour * 3600 + minute * 60 + second + fraction


def seconds_between(later, earlier):
    """Seconds from `earlier` to `later`, both from parse_utc()."""
    return (later[0] - earlier[0]) * 86400.0 + (later[1] - earlier[1])


def _require(obj, key, path, kind):
    if key not in obj:
        raise InputProblem("%s: missing key \"%s\"" % (path, key))
    value = obj[key]
    if kind == "number":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InputProblem("%s: \"%s\" must be a finite number, got %r" % (path, key, value))
    elif kind == "string":
        if not isinstance(value, str):
            raise InputProblem("%s: \"%s\" must be a string, got %r" % (path, key, value))
    return value


def read_report(path):
    try:
        with open(path, "r", encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise InputProblem("%s: cannot read: %s" % (path, e.strerror or e))
    try:
        report = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputProblem("%s:%d: not valid JSON: %s" % (path, e.lineno, e.msg))
    if not isinstance(report, dict):
        raise InputProblem("%s: the top level must be a JSON object" % path)
    t1_text = _require(report, "t1", path, "string")
    try:
        t1_s = parse_utc(t1_text)
    except ValueError as e:
        raise InputProblem("%s: \"t1\": %s" % (path, e))
    n = _require(report, "N", path, "number")
    if int(n) != n or n < 1:
        raise InputProblem("%s: \"N\" must be a positive integer, got %r" % (path, n))
    sigma = _require(report, "sigma_nT", path, "number")
    bias = _require(report, "bias_nT", path, "list")
    if (not isinstance(bias, list) or len(bias) != 3 or
            not all(isinstance(b, (int, float)) and not isinstance(b, bool) and math.isfinite(b) for b in bias)):
        raise InputProblem("%s: \"bias_nT\" must be an array of 3 finite numbers, got %r" % (path, bias))

    labels, corr = [], None
    if "correlation" in report and report["correlation"] is not None:
        corr = report["correlation"]
        labels = report.get("parameter_order")
        if not isinstance(labels, list) or not all(isinstance(s, str) for s in labels):
            raise InputProblem("%s: \"parameter_order\" must be an array of strings" % path)
        k = len(labels)
        if (not isinstance(corr, list) or len(corr) != k or
                not all(isinstance(row, list) and len(row) == k for row in corr)):
            raise InputProblem("%s: \"correlation\" must be a %dx%d array (one row and column per "
                               "\"parameter_order\" entry)" % (path, k, k))
        for i, row in enumerate(corr):
            for j, v in enumerate(row):
                if v is None:
                    continue  # undetermined (rank-deficient) entries may be null
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or abs(v) > 1 + 1e-9:
                    raise InputProblem("%s: \"correlation\"[%d][%d] must be a number in [-1, 1], got %r"
                                       % (path, i, j, v))
    return {
        "t1": t1_text, "t1_s": t1_s, "N": int(n), "sigma_nT": float(sigma),
        "bias_nT": [float(b) for b in bias], "tN": report.get("tN"),
        "parameters": report.get("parameters") if isinstance(report.get("parameters"), dict) else {},
        "parameter_order": labels, "correlation": corr,
    }


def read_motion(path, t1_s):
    try:
        f = open(path, "r", encoding="utf-8-sig", newline="")
    except OSError as e:
        raise InputProblem("%s: cannot read: %s" % (path, e.strerror or e))
    columns = {name: [] for name in MOTION_COLUMNS}
    t_min = []
    with f:
        header, index = None, None
        for line_no, line in enumerate(f, start=1):
            stripped = line.strip()
            if not stripped or stripped.startswith("#"):
                continue
            fields = [x.strip().strip('"') for x in next(csv.reader([stripped]))]
            if header is None:
                header = fields
                missing = [c for c in MOTION_COLUMNS if c not in header]
                if missing:
                    raise InputProblem("%s:%d: missing column(s) %s (expected %s)"
                                       % (path, line_no, ", ".join(missing), ",".join(MOTION_COLUMNS)))
                index = {c: header.index(c) for c in MOTION_COLUMNS}
                continue
            if len(fields) != len(header):
                raise InputProblem("%s:%d: %d fields, the header has %d" % (path, line_no, len(fields), len(header)))
            for c in MOTION_COLUMNS:
                text = fields[index[c]]
                if c == "time":
                    try:
                        t_s = parse_utc(text)
                    except ValueError as e:
                        raise InputProblem("%s:%d: time: %s" % (path, line_no, e))
                    minutes = seconds_between(t_s, t1_s) / 60.0
                    if t_min and minutes <= t_min[-1]:
                        raise InputProblem("%s:%d: time: not after the previous row (%s)" % (path, line_no, text))
                    t_min.append(minutes)
                    columns[c].append(text)
                    continue
                try:
                    v = float(text)
                except ValueError:
                    raise InputProblem("%s:%d: %s: not a number: %r" % (path, line_no, c, text))
                if not math.isfinite(v) and c not in NAN_ALLOWED:
                    raise InputProblem("%s:%d: %s: not a finite number: %r" % (path, line_no, c, text))
                columns[c].append(v)
        if header is None:
            raise InputProblem("%s: empty file (no header line)" % path)
        if not t_min:
            raise InputProblem("%s: no data rows" % path)
    columns["t_min"] = t_min
    return columns


# ----------------------------------------------------------------------------- series

def build_series(report, motion):
    """The arrays the figures show, in plotting units."""
    bias = report["bias_nT"]
    series = {
        "t1": report["t1"], "N": report["N"], "sigma_nT": report["sigma_nT"], "bias_nT": bias,
        "t_min": motion["t_min"],
        "psi_deg": motion["psi"], "theta_deg": motion["theta"], "phi_deg": motion["phi"],
        "omega_deg_s": [motion["omega1"], motion["omega2"], motion["omega3"]],
        "delta_deg": motion["delta"],
        "measured_minus_bias_nT": [], "model_minus_bias_nT": [], "residual_nT": [],
        "parameter_order": report["parameter_order"], "correlation": report["correlation"],
    }
    for i in range(3):
        model = motion["h%d_model" % (i + 1)]
        res = motion["res%d" % (i + 1)]
        series["model_minus_bias_nT"].append([m - bias[i] for m in model])
        series["measured_minus_bias_nT"].append([m + r - bias[i] for m, r in zip(model, res)])
        series["residual_nT"].append(list(res))
    series["span_min"] = motion["t_min"][-1] - motion["t_min"][0]
    series["title"] = title_text(report, series)
    return series


def _format_value_sigma(entry, undetermined=False):
    value = entry.get("value") if isinstance(entry, dict) else entry
    sigma = entry.get("sigma") if isinstance(entry, dict) else None
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return None
    if isinstance(sigma, (int, float)) and not isinstance(sigma, bool) and math.isfinite(sigma) and sigma > 0:
        digits = max(0, min(8, 1 - int(math.floor(math.log10(sigma)))))
        return "%.*f (%.2g)" % (digits, value, sigma)
    return "%.4g (%s)" % (value, "undetermined" if undetermined else "fixed")


def title_text(report, series):
    t1 = report["t1"].replace("T", " ").rstrip("Z")
    if "." in t1:
        t1 = t1[:t1.index(".") + 2]  # tenths of a second are enough for a title
    line1 = (r"$t_1$ = %s UTC,   $N$ = %d,   $t_N - t_1$ = %.1f min,   $\sigma$ = %.0f nT"
             % (t1, report["N"], series["span_min"], report["sigma_nT"]))
    parts = []
    undetermined = {u.get("name") for u in report.get("undetermined", []) if isinstance(u, dict)}
    for name in ("lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3"):
        if name in report["parameters"]:
            text = _format_value_sigma(report["parameters"][name], name in undetermined)
            if text is not None:
                parts.append("%s = %s" % (PARAMETER_LABELS.get(name, name), text))
    # Five parameters a line keeps the caption inside the figure's width.
    lines = [",   ".join(parts[i:i + 5]) for i in range(0, len(parts), 5)]
    return "\n".join([line1] + lines)


# ----------------------------------------------------------------------------- drawing

def _break_wraps(t, y, jump=180.0):
    """Copies of t, y with NaN inserted where y jumps by more than `jump` (angle wrap), so the
    line is not drawn across the wrap."""
    tt, yy = [], []
    for k in range(len(y)):
        if k > 0 and math.isfinite(y[k]) and math.isfinite(y[k - 1]) and abs(y[k] - y[k - 1]) > jump:
            tt.append(0.5 * (t[k] + t[k - 1]))
            yy.append(float("nan"))
        tt.append(t[k])
        yy.append(y[k])
    return tt, yy


def _title_and_legend(ax, title, legend=True):
    """Title on the left above the axes, legend on the right above the axes (off the data)."""
    ax.set_title(title, loc="left")
    if legend:
        ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=4, frameon=False,
                  borderaxespad=0.15, handlelength=1.6, columnspacing=1.2)


def _style(plt):
    plt.rcParams.update({
        "font.size": 9.5, "axes.titlesize": 10, "axes.labelsize": 9.5, "legend.fontsize": 8.5,
        "xtick.labelsize": 8.5, "ytick.labelsize": 8.5, "axes.grid": True, "grid.alpha": 0.35,
        "grid.linewidth": 0.5, "axes.linewidth": 0.7, "lines.linewidth": 1.0,
        "axes.spines.top": False, "axes.spines.right": False, "font.family": "DejaVu Sans",
        "mathtext.fontset": "dejavusans", "savefig.dpi": FIGURE_DPI, "pdf.fonttype": 42,
    })


COMPONENT_COLOURS = ["#1f77b4", "#d62728", "#2ca02c"]


def draw_fit(plt, series):
    from matplotlib.gridspec import GridSpec
    fig = plt.figure(figsize=FIGURE_SIZE_IN, dpi=FIGURE_DPI)
    outer = GridSpec(2, 1, figure=fig, height_ratios=[1.0, 1.55], hspace=0.22,
                     left=0.055, right=0.985, top=0.875, bottom=0.06)
    top = outer[0].subgridspec(1, 3, wspace=0.2)
    bottom = outer[1].subgridspec(3, 2, wspace=0.16, hspace=0.12)
    t = series["t_min"]
    t_lim = (t[0], t[-1]) if t[-1] > t[0] else (t[0] - 0.5, t[0] + 0.5)

    ax = fig.add_subplot(top[0, 0])
    for y, label, colour in ((series["psi_deg"], r"$\psi$", "#1f77b4"),
                             (series["theta_deg"], r"$\theta$", "#d62728"),
                             (series["phi_deg"], r"$\varphi$", "#2ca02c")):
        tt, yy = _break_wraps(t, y)
        ax.plot(tt, yy, color=colour, label=label)
    ax.set_ylabel("Euler angles 3-1-3 of B in Z (deg)")
    ax.set_ylim(-185, 185)
    ax.set_yticks(range(-180, 181, 90))
    _title_and_legend(ax, "Attitude")

    ax = fig.add_subplot(top[0, 1])
    for i in range(3):
        ax.plot(t, series["omega_deg_s"][i], color=COMPONENT_COLOURS[i], label=r"$\omega_%d$" % (i + 1))
    ax.set_ylabel(r"angular velocity in B (deg/s)")
    _title_and_legend(ax, "Angular velocity")

    ax = fig.add_subplot(top[0, 2])
    ax.plot(t, series["delta_deg"], color="#7f3f98")
    ax.set_ylabel(r"$\delta$ (deg)")
    ax.set_ylim(-2, 182)
    ax.set_yticks(range(0, 181, 45))
    _title_and_legend(ax, r"Angle $\delta$ between the field and the dipole", legend=False)
    for a in fig.axes:
        a.set_xlim(*t_lim)
        a.set_xlabel(r"$t - t_1$ (min)")

    left_axes, right_axes = [], []
    for i in range(3):
        ax = fig.add_subplot(bottom[i, 0], sharex=left_axes[0] if left_axes else None)
        ax.plot(t, series["measured_minus_bias_nT"][i], color="0.45", linewidth=0.6, marker="o",
                markersize=1.8, markerfacecolor="none", markeredgewidth=0.5,
                label=r"measured $h_i^{(n)} - \Delta_i$" if i == 0 else None)
        ax.plot(t, series["model_minus_bias_nT"][i], color=COMPONENT_COLOURS[i], linewidth=1.1,
                label=r"model $\hat h_i(t)$" if i == 0 else None)
        ax.set_ylabel(r"$h_%d - \Delta_%d$ (nT)" % (i + 1, i + 1))
        left_axes.append(ax)
        ax = fig.add_subplot(bottom[i, 1], sharex=left_axes[0])
        ax.plot(t, series["residual_nT"][i], linestyle="none", marker=".", markersize=2.2,
                color=COMPONENT_COLOURS[i])
        ax.axhline(0.0, color="0.2", linewidth=0.6)
        ax.set_ylabel(r"$h_%d$ residual (nT)" % (i + 1))
        right_axes.append(ax)
    _title_and_legend(left_axes[0], "Measurements minus bias and model, device frame D")
    _title_and_legend(right_axes[0], r"Residuals $h_i^{(n)} - \hat h_i(t_n) - \Delta_i$", legend=False)
    for axes in (left_axes, right_axes):
        for ax in axes[:-1]:
            ax.tick_params(labelbottom=False)
        axes[-1].set_xlabel(r"$t - t_1$ (min)")
        for ax in axes:
            ax.set_xlim(*t_lim)
    # One symmetric residual scale for the three components.
    r_max = max((abs(v) for comp in series["residual_nT"] for v in comp if math.isfinite(v)), default=1.0)
    for ax in right_axes:
        ax.set_ylim(-1.08 * r_max, 1.08 * r_max)
    fig.suptitle(series["title"], fontsize=11.5, y=0.985, va="top")
    return fig


def draw_correlation(plt, series):
    import numpy as np
    labels = series["parameter_order"]
    k = len(labels)
    c = np.array([[np.nan if v is None else float(v) for v in row] for row in series["correlation"]], dtype=float)
    fig, ax = plt.subplots(figsize=CORRELATION_SIZE_IN, dpi=FIGURE_DPI)
    image = ax.imshow(np.ma.masked_invalid(c), cmap="RdBu_r", vmin=-1.0, vmax=1.0, interpolation="nearest")
    ax.grid(False)
    ax.set_xticks(range(k))
    ax.set_yticks(range(k))
    names = [PARAMETER_LABELS.get(s, s) for s in labels]
    ax.set_xticklabels(names, rotation=0)
    ax.set_yticklabels(names)
    ax.tick_params(length=0)
    for spine in ax.spines.values():
        spine.set_visible(False)
    font = 9 if k <= 10 else (7 if k <= 14 else 5.5)
    for i in range(k):
        for j in range(k):
            v = c[i, j]
            text = "—" if not np.isfinite(v) else ("%.2f" % v)
            ax.text(j, i, text, ha="center", va="center", fontsize=font,
                    color="white" if np.isfinite(v) and abs(v) > 0.6 else "black")
    bar = fig.colorbar(image, ax=ax, fraction=0.046, pad=0.03)
    bar.set_label("correlation coefficient")
    ax.set_title("Parameter correlation matrix\n" + series["title"].split("\n")[0], fontsize=9.5)
    fig.subplots_adjust(left=0.1, right=0.9, top=0.88, bottom=0.06)
    return fig


def _temporary_next_to(path):
    """A new temporary file in the directory of `path`, with the permissions a plain open() would
    give (mkstemp makes it 0600)."""
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=directory)
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)
    return fd, tmp


def save_atomically(fig, path, fmt):
    fd, tmp = _temporary_next_to(path)
    try:
        with os.fdopen(fd, "wb") as f:
            fig.savefig(f, format=fmt, dpi=FIGURE_DPI)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _json_safe(obj):
    """The object with non-finite floats replaced by None (JSON null), so the file is strict JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


def write_json_atomically(obj, path):
    fd, tmp = _temporary_next_to(path)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(_json_safe(obj), f, allow_nan=False)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


# ----------------------------------------------------------------------------- main

def main(argv):
    parser = argparse.ArgumentParser(
        prog="magrec_plot.py",
        description="Draw the seed's figure (fit.png, fit.pdf) and correlation.png of a magrec result.")
    parser.add_argument("dir", help="result directory with report.json and motion.csv")
    parser.add_argument("--out-prefix", default=None,
                        help="prefix of the output files (default DIR/): writes PREFIXfit.png, "
                             "PREFIXfit.pdf, PREFIXcorrelation.png")
    parser.add_argument("--dump-series", metavar="FILE.json", default=None,
                        help="also write the plotted arrays to FILE.json")
    args = parser.parse_args(argv)

    prefix = args.out_prefix if args.out_prefix is not None else os.path.join(args.dir, "")
    try:
        report = read_report(os.path.join(args.dir, "report.json"))
        motion = read_motion(os.path.join(args.dir, "motion.csv"), report["t1_s"])
    except InputProblem as e:
        print("magrec_plot: error: %s" % e, file=sys.stderr)
        return EXIT_BAD_INPUT
    if len(motion["t_min"]) != report["N"]:
        print("magrec_plot: warning: motion.csv has %d rows, report.json says N = %d"
              % (len(motion["t_min"]), report["N"]), file=sys.stderr)
    series = build_series(report, motion)

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("magrec_plot: error: matplotlib is not installed; install it with "
              "`apt-get install python3-matplotlib`", file=sys.stderr)
        return EXIT_NO_MATPLOTLIB

    written = []
    try:
        out_dir = os.path.dirname(os.path.abspath(prefix + "fit.png"))
        if not os.path.isdir(out_dir):
            print("magrec_plot: error: output directory does not exist: %s" % out_dir, file=sys.stderr)
            return EXIT_BAD_INPUT
        _style(plt)
        fig = draw_fit(plt, series)
        for fmt in ("png", "pdf"):
            path = prefix + "fit." + fmt
            save_atomically(fig, path, fmt)
            written.append(path)
        plt.close(fig)
        if series["correlation"] is not None and len(series["parameter_order"]) > 0:
            fig = draw_correlation(plt, series)
            path = prefix + "correlation.png"
            save_atomically(fig, path, "png")
            written.append(path)
            plt.close(fig)
        else:
            print("magrec_plot: note: report.json has no correlation matrix; correlation.png not written",
                  file=sys.stderr)
        if args.dump_series:
            series["figure_size_in"] = list(FIGURE_SIZE_IN)
            series["dpi"] = FIGURE_DPI
            series["files"] = written
            write_json_atomically(series, args.dump_series)
    except OSError as e:
        print("magrec_plot: error: cannot write %s: %s" % (e.filename or "output", e.strerror or e), file=sys.stderr)
        return EXIT_FAILURE
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
