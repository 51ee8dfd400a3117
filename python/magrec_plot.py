#!/usr/bin/python3
"""magrec_plot.py: the seed's figure of a magrec fit, and the parameter correlation matrix.

Usage:  magrec_plot.py DIR [--out-prefix P] [--dump-series FILE.json] [--dump-texts FILE.json]
        magrec_plot.py --decimate-json IN.json OUT.json      (the display decimation alone, for tests)
        magrec_plot.py --wait-for-request                    (for `magrec fit`: see wait_for_request)

Reads DIR/report.json and DIR/motion.csv (the formats of docs/design.md section 4), and
DIR/gyro-check.csv when report.json has "gyro_check", and writes P + "fit.png", P + "fit.pdf" and
P + "correlation.png" (P defaults to "DIR/"):

* header: t1, N, the span and sigma; the parameters with their sigmas ("undetermined" or "fixed"
  when report.json says so); the fit diagnostics (report.json "diagnostics": the verdict in words,
  sigma_fit, the model-free noise estimate and their ratio, the lag-1 autocorrelation of the
  residuals per axis, the whiteness test, the samples rejected and down-weighted), and a red
  banner "SUSPECT: <reason>" across the top when the verdict is "suspect";
* top: the Euler angles psi, theta, phi (deg) of the body frame B relative to the orbit frame Z
  (sequence 3-1-3), the body angular velocity omega_1..3 (deg/s, B frame), when a gyro check is
  there the gyro's rates against the reconstructed ones A omega_B per device axis (deg/s, gyro
  bias removed, the RMS of their difference in the legend), and delta (deg, the angle between the field and the estimated
  dipole), against time in minutes from t1;
* bottom left: for each device-frame component i, the measurement minus the bias,
  h_i - Delta_i = h_model_i + res_i - Delta_i (nT), as markers joined by lines, with the model
  curve h_model_i - Delta_i over it (motion.csv's h_model includes the bias Delta);
* bottom right: the residuals res_i = h_i - h_model_i (nT) as markers.

Display decimation. A curve with more than DECIMATE_FACTOR samples per pixel column of its axes
is drawn through a subset of its own samples: in every pixel column, and separately in every
unbroken run of the curve (runs end at a non-finite value or at an angle wrap), the first, the
last, the smallest and the largest sample. The drawn line covers the same pixels' vertical
extent as the full line (the envelope is kept), every point drawn is a sample exactly, and the
joins between columns are the true segments.
Fewer samples than that are drawn all. fit.pdf is vector, decimated the same way; fit.pdf and
correlation.png are drawn in forked children while this process draws fit.png.

--dump-series FILE.json writes the exact arrays that were plotted (time in minutes, angles,
rates, measured and model curves, residuals, the correlation matrix and its labels; and under
"displayed" the decimated points of every curve with its pixel columns and x range), so a test
can compare them with the numbers of report.json and motion.csv (a non-finite value, e.g. an
undefined delta, is written as null). Angle curves are drawn with a line break where psi or phi
wraps through +-180 deg; the dumped arrays are the unbroken values.
--dump-texts FILE.json writes every text drawn on each figure (with its colour and the banner's
background colour), so a test can check that the verdict is said in words.

Outputs are written atomically (a temporary file in the same directory, then a rename).
Exit codes: 0 done, 2 missing or malformed input (message names file:line), 3 failure while
drawing or writing, 4 matplotlib is not installed.
Runs with /usr/bin/python3 and Debian's python3-matplotlib and python3-numpy; Agg canvas, no
pyplot (its import costs a tenth of a second). Labels use Unicode (DejaVu Sans has every glyph)
instead of mathtext, whose parser costs about as much as a whole figure.
"""

import argparse
import csv
import datetime
import itertools
import json
import math
import os
import re
import sys
import tempfile
import textwrap
import time

try:
    import numpy as np
except ImportError:  # matplotlib needs numpy too: main() says how to install both
    np = None

EXIT_BAD_INPUT = 2
EXIT_FAILURE = 3
EXIT_NO_MATPLOTLIB = 4

MOTION_COLUMNS = ["time", "q0", "q1", "q2", "q3", "omega1", "omega2", "omega3", "psi", "theta", "phi",
                  "delta", "h1_model", "h2_model", "h3_model", "res1", "res2", "res3"]
GYRO_COLUMNS = ["time", "omega_gyro1_deg_s", "omega_gyro2_deg_s", "omega_gyro3_deg_s",
                "omega_model1_deg_s", "omega_model2_deg_s", "omega_model3_deg_s"]
# Columns where a non-finite value is allowed (delta is undefined when the dipole is zero).
NAN_ALLOWED = {"delta"}

FIGURE_SIZE_IN = (16.0, 10.0)
FIGURE_DPI = 120
CORRELATION_SIZE_IN = (7.5, 6.5)
# Decimate a curve when it has more than this many samples per pixel column (each column keeps
# at most 4 per unbroken run, so below 4 there is nothing to gain).
DECIMATE_FACTOR = 4
# PNG compression: zlib level 3 is ~2x faster than the default 6 for files ~10 % larger.
PNG_COMPRESS_LEVEL = 3

# Display names of the fitted quantities (report "parameter_order").
PARAMETER_LABELS = {
    "lambda": "λ", "mu": "μ", "gamma": "γ", "alpha": "α", "beta": "β",
    "p1": "p₁", "p2": "p₂", "p3": "p₃", "omega1": "ω₁", "omega2": "ω₂", "omega3": "ω₃",
    "theta1": "ϑ₁", "theta2": "ϑ₂", "theta3": "ϑ₃",
}
SUBSCRIPT = {1: "₁", 2: "₂", 3: "₃"}
BANNER_COLOUR = "#c62828"
GOOD_COLOUR = "#1b5e20"


class Timer:
    """Phase times (process CPU and wall, s) printed to stderr by --timing."""

    def __init__(self):
        self.enabled = False
        self.last = self.start = (time.process_time(), time.perf_counter())
        self.rows = []

    def mark(self, what):
        now = (time.process_time(), time.perf_counter())
        self.rows.append((what, now[0] - self.last[0], now[1] - self.last[1]))
        self.last = now

    def report(self, prefix=""):
        if not self.enabled:
            return
        for what, cpu, wall in self.rows:
            print("magrec_plot: timing: %s%-28s cpu %6.3f s  wall %6.3f s" % (prefix, what, cpu, wall), file=sys.stderr)
        self.rows = []


TIMER = Timer()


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
        if not _is_number(value) or not math.isfinite(value):
            raise InputProblem("%s: \"%s\" must be a finite number, got %r" % (path, key, value))
    elif kind == "string":
        if not isinstance(value, str):
            raise InputProblem("%s: \"%s\" must be a string, got %r" % (path, key, value))
    return value


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite(v):
    return _is_number(v) and math.isfinite(v)


def _number_list(v, n):
    """v as a list of n floats when it is an array of n finite numbers, else None."""
    if isinstance(v, list) and len(v) == n and all(_finite(x) for x in v):
        return [float(x) for x in v]
    return None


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
    if _number_list(bias, 3) is None:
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
                if not _finite(v) or abs(v) > 1 + 1e-9:
                    raise InputProblem("%s: \"correlation\"[%d][%d] must be a number in [-1, 1], got %r"
                                       % (path, i, j, v))
    # Which parameters have no sigma and why (keys added with the identifiability checks; older
    # reports have neither, and a parameter without a sigma is then "fixed").
    undetermined = {}
    if isinstance(report.get("undetermined"), list):
        for entry in report["undetermined"]:
            if isinstance(entry, dict) and isinstance(entry.get("name"), str):
                undetermined[entry["name"]] = entry.get("reason") if isinstance(entry.get("reason"), str) else ""
            elif isinstance(entry, str):
                undetermined[entry] = ""
    fixed = None
    if isinstance(report.get("fixed"), list):
        fixed = [s for s in report["fixed"] if isinstance(s, str)]
    return {
        "t1": t1_text, "t1_s": t1_s, "N": int(n), "sigma_nT": float(sigma),
        "bias_nT": [float(b) for b in bias], "tN": report.get("tN"),
        "parameters": report.get("parameters") if isinstance(report.get("parameters"), dict) else {},
        "parameter_order": labels, "correlation": corr,
        "diagnostics": report.get("diagnostics") if isinstance(report.get("diagnostics"), dict) else None,
        "undetermined": undetermined if "undetermined" in report else None, "fixed": fixed,
        "gyro_check": report.get("gyro_check") if isinstance(report.get("gyro_check"), dict) else None,
    }


def read_table(path, wanted, t1_s, nan_allowed=()):
    """The columns `wanted` (the first is the time) of the CSV at `path` as float64 arrays, with
    "t_min" the minutes from t1_s. Takes a vectorised path (numpy's C parser, fixed-layout ISO
    times decoded as byte arrays) and, when anything about the file is unusual or wrong, reads it
    again row by row: that path accepts every form the format allows and reports a problem as
    file:line. Both give the same numbers (the same correctly rounded decimal conversions and the
    same floating-point operations on the time)."""
    try:
        with open(path, "r", encoding="utf-8-sig", newline="") as f:
            text = f.read()
    except OSError as e:
        raise InputProblem("%s: cannot read: %s" % (path, e.strerror or e))
    except UnicodeDecodeError as e:
        raise InputProblem("%s: not UTF-8 text: %s" % (path, e))
    fast = _read_table_fast(text, wanted, t1_s, nan_allowed)
    if fast is not None:
        return fast
    return _read_table_checked(path, text, wanted, t1_s, nan_allowed)


def _data_lines(text):
    """(header line, data lines) when the file is plain (no comments, blank lines or quotes after
    the header), else None. Searches the text in place: a copy of a 200 000-row file costs more
    than the searches."""
    at = 0
    while True:  # skip the comments and blank lines before the header
        end = text.find("\n", at)
        if end < 0:
            return None
        line = text[at:end].strip()
        if line and not line.startswith("#"):
            break
        at = end + 1
    body = end + 1
    for bad in ('"', "\n#", "\n\n", "\r\n\r", "\n\r"):
        if text.find(bad, body) >= 0:
            return None
    if text.startswith("#", body) or text.startswith("\r", body):
        return None
    lines = text.split("\n")
    header_index = text.count("\n", 0, end)
    data = lines[header_index + 1:]
    if data and data[-1] == "":
        data.pop()
    if "\r" in text:
        data = [l[:-1] if l.endswith("\r") else l for l in data]
    if not data or not data[-1].strip():
        return None
    return lines[header_index].rstrip("\r"), data


def _times_fast(times, t1_s):
    """Minutes from t1_s of ISO times that all have one layout "YYYY-MM-DDTHH:MM:SS[.f...][Z]",
    or None when they do not (or a field is out of range)."""
    n = len(times)
    width = len(times[0])
    try:
        raw = "".join(times).encode("ascii")
    except UnicodeEncodeError:
        return None
    if len(raw) != n * width or width < 19:
        return None
    b = np.frombuffer(raw, dtype=np.uint8).reshape(n, width)
    zulu = times[0].endswith("Z")
    body = width - 1 if zulu else width
    if body < 19:
        return None
    if zulu and not np.all(b[:, -1] == ord("Z")):
        return None
    if body == 20 or (body > 20 and not np.all(b[:, 19] == ord("."))) or body - 20 > 15:
        return None  # a bare "." or more fraction digits than a double holds: the slow path
    fixed = {4: "-", 7: "-", 13: ":", 16: ":"}
    for pos, ch in fixed.items():
        if not np.all(b[:, pos] == ord(ch)):
            return None
    if not np.all((b[:, 10] == ord("T")) | (b[:, 10] == ord(" "))):
        return None
    digit_pos = [p for p in range(body) if p not in fixed and p not in (10, 19)]
    d = b[:, digit_pos].astype(np.int64) - ord("0")
    if np.any((d < 0) | (d > 9)):
        return None

    def number(first, count):
        value = np.zeros(n, dtype=np.int64)
        for k in range(count):
            value = value * 10 + d[:, first + k]
        return value

    year, month, day = number(0, 4), number(4, 2), number(6, 2)
    hour, minute, second = number(8, 2), number(10, 2), number(12, 2)
    if np.any((month < 1) | (month > 12) | (day < 1) | (hour > 23) | (minute > 59) | (second > 59)):
        return None
    leap = ((year % 4 == 0) & (year % 100 != 0)) | (year % 400 == 0)
    month_days = np.array([31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31])[month - 1] + (leap & (month == 2))
    if np.any(day > month_days) or np.any(year < 1):
        return None
    # Days since 2000-01-01 (proleptic Gregorian, days-from-civil).
    y = year - (month <= 2)
    era = y // 400
    yoe = y - era * 400
    doy = (153 * (month + np.where(month > 2, -3, 9)) + 2) // 5 + day - 1
    doe = yoe * 365 + yoe // 4 - yoe // 100 + doy
    days = era * 146097 + doe - 730425  # 730425 = days from 0000-03-01 to 2000-01-01
    seconds = (hour * 3600 + minute * 60 + second).astype(np.float64)
    if body > 20:
        digits = body - 20
        seconds = seconds + number(14, digits) / float(10 ** digits)  # = float("0.ddd"), correctly rounded
    t_min = ((days - t1_s[0]) * 86400.0 + (seconds - t1_s[1])) / 60.0
    return t_min


def _read_table_fast(text, wanted, t1_s, nan_allowed):
    split = _data_lines(text)
    if split is None:
        return None
    header_line, data = split
    header = [x.strip() for x in header_line.split(",")]
    if any(c not in header for c in wanted) or len(set(header)) != len(header):
        return None
    index = {c: header.index(c) for c in wanted}
    numeric = [c for c in wanted if c != "time"]
    try:
        values = np.loadtxt(data, delimiter=",", usecols=[index[c] for c in numeric], dtype=np.float64,
                            ndmin=2, comments=None)
    except (ValueError, IndexError, TypeError):
        return None
    # loadtxt with usecols does not check that every row has the header's number of fields.
    counts = set(map(str.count, data, itertools.repeat(",", len(data))))
    if values.shape[0] != len(data) or counts != {len(header) - 1}:
        return None
    ti = index["time"]
    if ti == 0:
        times = [line.partition(",")[0].strip() for line in data]
    else:
        times = [line.split(",")[ti].strip() for line in data]
    t_min = _times_fast(times, t1_s)
    if t_min is None or (len(t_min) > 1 and not np.all(np.diff(t_min) > 0)):
        return None
    columns = {"t_min": t_min}
    for k, c in enumerate(numeric):
        col = np.ascontiguousarray(values[:, k])
        if c not in nan_allowed and not np.all(np.isfinite(col)):
            return None
        columns[c] = col
    return columns


def _read_table_checked(path, text, wanted, t1_s, nan_allowed):
    """Row by row, with the diagnostics."""
    columns = {name: [] for name in wanted}
    t_min = []
    header, index = None, None
    for line_no, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        fields = [x.strip().strip('"') for x in next(csv.reader([stripped]))]
        if header is None:
            header = fields
            missing = [c for c in wanted if c not in header]
            if missing:
                raise InputProblem("%s:%d: missing column(s) %s (expected %s)"
                                   % (path, line_no, ", ".join(missing), ",".join(wanted)))
            index = {c: header.index(c) for c in wanted}
            continue
        if len(fields) != len(header):
            raise InputProblem("%s:%d: %d fields, the header has %d" % (path, line_no, len(fields), len(header)))
        for c in wanted:
            text_value = fields[index[c]]
            if c == "time":
                try:
                    t_s = parse_utc(text_value)
                except ValueError as e:
                    raise InputProblem("%s:%d: time: %s" % (path, line_no, e))
                minutes = seconds_between(t_s, t1_s) / 60.0
                if t_min and minutes <= t_min[-1]:
                    raise InputProblem("%s:%d: time: not after the previous row (%s)" % (path, line_no, text_value))
                t_min.append(minutes)
                continue
            try:
                v = float(text_value)
            except ValueError:
                raise InputProblem("%s:%d: %s: not a number: %r" % (path, line_no, c, text_value))
            if not math.isfinite(v) and c not in nan_allowed:
                raise InputProblem("%s:%d: %s: not a finite number: %r" % (path, line_no, c, text_value))
            columns[c].append(v)
    if header is None:
        raise InputProblem("%s: empty file (no header line)" % path)
    if not t_min:
        raise InputProblem("%s: no data rows" % path)
    out = {c: np.array(columns[c], dtype=np.float64) for c in wanted if c != "time"}
    out["t_min"] = np.array(t_min, dtype=np.float64)
    return out


def read_motion(path, t1_s):
    return read_table(path, MOTION_COLUMNS, t1_s, NAN_ALLOWED)


# ----------------------------------------------------------------------------- decimation

def break_runs(y, jump=None):
    """Run number of every sample of y: a new run starts after a non-finite value and, with
    `jump`, where two consecutive finite values differ by more than `jump` (an angle wrap). The
    full curve is drawn with a line break between runs. Non-finite samples get run -1."""
    y = np.asarray(y, dtype=np.float64)
    finite = np.isfinite(y)
    start = np.zeros(len(y), dtype=bool)
    if len(y) > 1:
        start[1:] = ~finite[:-1]
        if jump is not None:
            both = finite[1:] & finite[:-1]
            with np.errstate(invalid="ignore"):
                start[1:] |= both & (np.abs(np.diff(y)) > jump)
    run = np.cumsum(start)
    run[~finite] = -1
    return run


def pixel_columns(x, x_lo, x_hi, columns):
    """Pixel column (0 .. columns-1) of each x on an axis from x_lo to x_hi `columns` pixels wide."""
    if x_hi <= x_lo:
        return np.zeros(len(x), dtype=np.int64)
    c = np.floor((np.asarray(x, dtype=np.float64) - x_lo) * (columns / (x_hi - x_lo))).astype(np.int64)
    return np.clip(c, 0, columns - 1)


def envelope_indices(x, y, x_lo, x_hi, columns, jump=None):
    """Indices (ascending) of the samples kept for display: in each pixel column and each run
    (break_runs), the first, the last, the smallest and the largest finite sample. x must be
    increasing. Vectorised: O(n), no sort."""
    y = np.asarray(y, dtype=np.float64)
    run = break_runs(y, jump)
    idx = np.flatnonzero(run >= 0)
    if len(idx) == 0:
        return idx
    col = pixel_columns(np.asarray(x)[idx], x_lo, x_hi, columns)
    r = run[idx]
    new = np.ones(len(idx), dtype=bool)
    new[1:] = (col[1:] != col[:-1]) | (r[1:] != r[:-1])
    starts = np.flatnonzero(new)
    ends = np.append(starts[1:], len(idx)) - 1
    group = np.cumsum(new) - 1
    yv = y[idx]
    sizes = ends - starts + 1

    def first_where(hit):
        pos = np.flatnonzero(hit)
        g = group[pos]
        keep = np.ones(len(pos), dtype=bool)
        keep[1:] = g[1:] != g[:-1]
        return pos[keep]

    lo = np.minimum.reduceat(yv, starts)
    hi = np.maximum.reduceat(yv, starts)
    at_min = first_where(yv == np.repeat(lo, sizes))
    at_max = first_where(yv == np.repeat(hi, sizes))
    kept = np.unique(np.concatenate([starts, ends, at_min, at_max]))
    return idx[kept]


def display_points(x, y, x_lo, x_hi, columns, jump=None, force=False):
    """(x, y, decimated) of what to draw: all samples when there are at most DECIMATE_FACTOR per
    pixel column (unless `force`), else envelope_indices(); in both cases with a NaN between runs,
    so the line breaks where the full curve does."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    decimate = force or len(y) > DECIMATE_FACTOR * columns
    if decimate:
        keep = envelope_indices(x, y, x_lo, x_hi, columns, jump)
    else:
        keep = np.flatnonzero(np.isfinite(y))
    run = break_runs(y, jump)[keep]
    xs, ys = x[keep], y[keep]
    cut = np.flatnonzero(run[1:] != run[:-1]) + 1
    if len(cut):
        xs = np.insert(xs, cut, 0.5 * (xs[cut - 1] + xs[cut]))
        ys = np.insert(ys, cut, np.nan)
    return xs, ys, decimate


# ----------------------------------------------------------------------------- series

def build_series(report, motion, gyro=None):
    """The arrays the figures show, in plotting units."""
    bias = report["bias_nT"]
    t = motion["t_min"]
    series = {
        "t1": report["t1"], "N": report["N"], "sigma_nT": report["sigma_nT"], "bias_nT": bias,
        "t_min": t,
        "psi_deg": motion["psi"], "theta_deg": motion["theta"], "phi_deg": motion["phi"],
        "omega_deg_s": [motion["omega1"], motion["omega2"], motion["omega3"]],
        "delta_deg": motion["delta"],
        "measured_minus_bias_nT": [], "model_minus_bias_nT": [], "residual_nT": [],
        "parameter_order": report["parameter_order"], "correlation": report["correlation"],
    }
    for i in range(3):
        model = motion["h%d_model" % (i + 1)]
        res = motion["res%d" % (i + 1)]
        series["model_minus_bias_nT"].append(model - bias[i])
        series["measured_minus_bias_nT"].append(model + res - bias[i])
        series["residual_nT"].append(res)
    series["span_min"] = float(t[-1] - t[0])
    if gyro is not None:
        series["gyro"] = gyro_series(report, gyro)
    series["title"] = title_text(report, series)
    series["diagnostics_text"], series["banner"], series["verdict"] = diagnostics_text(report)
    return series


def gyro_series(report, gyro):
    """Gyro and reconstructed rates per axis (deg/s, bias removed) and the RMS of their
    difference: report.json's gyro_check "rms_deg_s" when it has it, else computed here."""
    check = report["gyro_check"] or {}
    measured = [gyro["omega_gyro%d_deg_s" % (i + 1)] for i in range(3)]
    model = [gyro["omega_model%d_deg_s" % (i + 1)] for i in range(3)]
    rms = _number_list(check.get("rms_deg_s"), 3)
    source = "report.json"
    if rms is None:
        rms = [float(np.sqrt(np.mean((measured[i] - model[i]) ** 2))) for i in range(3)]
        source = "gyro-check.csv"
    return {"t_min": gyro["t_min"], "gyro_deg_s": measured, "model_deg_s": model, "rms_deg_s": rms,
            "rms_source": source, "bias_deg_s": _number_list(check.get("bias_deg_s"), 3),
            "independent": check.get("independent", True) is not False}


def _parameter_status(report, name, entry):
    """'sigma', 'undetermined', 'fixed' or 'no sigma' for the caption."""
    undetermined = report.get("undetermined")
    fixed = report.get("fixed")
    if undetermined is not None and name in undetermined:
        return "undetermined"
    sigma = entry.get("sigma") if isinstance(entry, dict) else None
    if _finite(sigma) and sigma > 0:
        return "sigma"
    if (undetermined is None and fixed is None) or (fixed is not None and name in fixed):
        return "fixed"
    return "no sigma"


def _format_value_sigma(report, name, entry):
    value = entry.get("value") if isinstance(entry, dict) else entry
    if not _is_number(value):
        return None
    status = _parameter_status(report, name, entry)
    if status == "sigma":
        sigma = entry["sigma"]
        digits = max(0, min(8, 1 - int(math.floor(math.log10(sigma)))))
        return "%.*f (%.2g)" % (digits, value, sigma)
    return "%.4g (%s)" % (value, "no σ" if status == "no sigma" else status)


def title_text(report, series):
    t1 = report["t1"].replace("T", " ").rstrip("Z")
    if "." in t1:
        t1 = t1[:t1.index(".") + 2]  # tenths of a second are enough for a title
    line1 = ("t₁ = %s UTC,   N = %d,   duration %.1f min,   σ = %.0f nT"
             % (t1, report["N"], series["span_min"], report["sigma_nT"]))
    parts = []
    for name in ("lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3"):
        if name in report["parameters"]:
            text = _format_value_sigma(report, name, report["parameters"][name])
            if text is not None:
                parts.append("%s = %s" % (PARAMETER_LABELS.get(name, name), text))
    # Five parameters a line keeps the caption inside the figure's width.
    lines = [",   ".join(parts[i:i + 5]) for i in range(0, len(parts), 5)]
    undetermined = report.get("undetermined") or {}
    if undetermined:
        why = ";  ".join("%s: %s" % (PARAMETER_LABELS.get(k, k), v) if v else PARAMETER_LABELS.get(k, k)
                         for k, v in undetermined.items())
        lines.append(textwrap.shorten("undetermined by these data (no σ):  " + why, width=190, placeholder=" …"))
    return "\n".join([line1] + lines)


def _fmt_list(values, fmt):
    return ", ".join((fmt % v).replace("-", "−") for v in values)


def diagnostics_text(report):
    """(text line(s), banner text or None, verdict) of report.json's "diagnostics"; ("", None,
    None) for reports without it."""
    d = report.get("diagnostics")
    if d is None:
        return "", None, None
    verdict = d.get("verdict") if isinstance(d.get("verdict"), str) else None
    reason = d.get("reason") if isinstance(d.get("reason"), str) else ""
    parts = []
    noise = d.get("noise_nT")
    noise_value = noise.get("value") if isinstance(noise, dict) else (noise if _finite(noise) else None)
    ratio = d.get("sigma_ratio")
    text = "σ_fit = %.0f nT" % report["sigma_nT"]
    if _finite(noise_value):
        text += ",  noise = %.0f nT" % noise_value
        method = noise.get("method") if isinstance(noise, dict) else None
        if isinstance(method, str) and method:
            text += " (%s)" % textwrap.shorten(method, width=40, placeholder="…")
    if _finite(ratio):
        text += ",  σ_fit / noise = %.2f" % ratio
    parts.append(text)
    lag1 = _number_list(d.get("lag1_autocorrelation"), 3)
    if lag1 is not None:
        parts.append("lag-1 autocorrelation %s" % _fmt_list(lag1, "%.2f"))
    white = d.get("whiteness")
    if isinstance(white, dict) and _finite(white.get("p_value")):
        name = white.get("test") if isinstance(white.get("test"), str) else "whiteness"
        parts.append("%s p = %.2g" % (name, white["p_value"]))
    rms = _number_list(d.get("residual_rms_nT"), 3)
    if rms is not None:
        parts.append("residual RMS %s nT" % _fmt_list(rms, "%.0f"))
    for key, what in (("samples_rejected", "rejected"), ("samples_downweighted", "down-weighted")):
        k = d.get(key)
        if _is_number(k) and int(k) == k:
            parts.append("%d sample%s %s" % (k, "" if k == 1 else "s", what))
    if verdict == "good":
        head = "verdict: good" + (" (%s)" % reason if reason else "")
    elif verdict == "suspect":
        head = "verdict: SUSPECT"
    else:
        head = "verdict: %s" % (verdict if verdict else "not given")
    # At most two lines of ~165 characters, which fit the figure's width at 10.5 pt.
    line = "\n".join(textwrap.wrap(head + "  —  " + ",   ".join(parts), width=165, max_lines=2,
                                   placeholder=" …"))
    banner = None
    if verdict == "suspect":
        banner = "SUSPECT: " + (reason if reason else "the residuals show this is not the minimum or the model does not fit the data")
    return line, banner, verdict


# ----------------------------------------------------------------------------- drawing

def _title_and_legend(ax, title, legend=True, ncol=4):
    """Title on the left above the axes, legend on the right above the axes (off the data)."""
    ax.set_title(title, loc="left")
    if legend:
        ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=ncol, frameon=False,
                  borderaxespad=0.15, handlelength=1.6, columnspacing=1.2)


def _style(matplotlib):
    matplotlib.rcParams.update({
        "font.size": 9.5, "axes.titlesize": 10, "axes.labelsize": 9.5, "legend.fontsize": 8.5,
        "xtick.labelsize": 8.5, "ytick.labelsize": 8.5, "axes.grid": True, "grid.alpha": 0.35,
        "grid.linewidth": 0.5, "axes.linewidth": 0.7, "lines.linewidth": 1.0,
        "axes.spines.top": False, "axes.spines.right": False, "font.family": "DejaVu Sans",
        "savefig.dpi": FIGURE_DPI, "pdf.fonttype": 42, "axes.unicode_minus": True,
        "path.simplify": True,
        # A fixed title height: the automatic one measures every tick label of every axes at
        # each draw (a fifth of the figure's time); nothing is drawn on top of these axes.
        "axes.titley": 1.0, "axes.titlepad": 5.0,
    })


COMPONENT_COLOURS = ["#1f77b4", "#d62728", "#2ca02c"]


class Drawer:
    """Draws curves of one figure through display_points(), remembering what was shown (for
    --dump-series)."""

    def __init__(self, fig):
        self.fig = fig
        self.displayed = {}

    def columns(self, ax):
        width_in = ax.get_position().width * self.fig.get_figwidth()
        return max(1, int(round(width_in * self.fig.dpi)))

    def plot(self, ax, name, x, y, x_lim, jump=None, markers_only=False, **style):
        columns = self.columns(ax)
        xs, ys, decimated = display_points(x, y, x_lim[0], x_lim[1], columns, jump)
        self.displayed[name] = {"x": xs, "y": ys, "columns": columns, "x_range": list(x_lim),
                                "decimated": bool(decimated), "samples": int(len(y))}
        if markers_only and decimated:
            # The kept samples as markers and, joining them thinly, the vertical extent of every
            # pixel column that the full cloud of markers covers.
            line = ax.plot(xs, ys, linewidth=0.5, **style)
        elif markers_only:
            line = ax.plot(xs, ys, linestyle="none", **style)
        else:
            line = ax.plot(xs, ys, **style)
        return line


def _header_layout(series):
    """Figure-fraction positions of the banner, the title and the top of the axes."""
    height = FIGURE_SIZE_IN[1]
    banner_in = 0.0
    if series["banner"]:
        banner_lines = len(textwrap.wrap(series["banner"], width=150))
        banner_in = 0.12 + 0.24 * banner_lines
    title_lines = series["title"].count("\n") + 1
    if series["diagnostics_text"]:
        title_lines += series["diagnostics_text"].count("\n") + 1
    title_top = 1.0 - (banner_in + 0.06) / height
    axes_top = 1.0 - (banner_in + 0.06 + 0.2 * title_lines + 0.42) / height
    return banner_in / height, title_top, axes_top


def draw_fit(Figure, series):
    from matplotlib.patches import Rectangle
    fig = Figure(figsize=FIGURE_SIZE_IN, dpi=FIGURE_DPI)
    banner_h, title_top, axes_top = _header_layout(series)
    gyro = series.get("gyro")
    outer = fig.add_gridspec(2, 1, height_ratios=[1.0, 1.55], hspace=0.22,
                             left=0.055, right=0.985, top=axes_top, bottom=0.06)
    top = outer[0].subgridspec(1, 4 if gyro else 3, wspace=0.25 if gyro else 0.2)
    bottom = outer[1].subgridspec(3, 2, wspace=0.16, hspace=0.12)
    t = series["t_min"]
    t_lim = (float(t[0]), float(t[-1])) if t[-1] > t[0] else (float(t[0]) - 0.5, float(t[0]) + 0.5)
    draw = Drawer(fig)

    ax = fig.add_subplot(top[0, 0])
    for key, label, colour in (("psi_deg", "ψ", "#1f77b4"), ("theta_deg", "θ", "#d62728"),
                               ("phi_deg", "φ", "#2ca02c")):
        draw.plot(ax, key, t, series[key], t_lim, jump=180.0, color=colour, label=label)
    ax.set_ylabel("Euler angles 3-1-3 of B in Z (deg)")
    ax.set_ylim(-185, 185)
    ax.set_yticks(range(-180, 181, 90))
    _title_and_legend(ax, "Attitude")

    ax = fig.add_subplot(top[0, 1])
    for i in range(3):
        draw.plot(ax, "omega%d_deg_s" % (i + 1), t, series["omega_deg_s"][i], t_lim,
                  color=COMPONENT_COLOURS[i], label="ω%s" % SUBSCRIPT[i + 1])
    ax.set_ylabel("angular velocity in B (deg/s)")
    _title_and_legend(ax, "Angular velocity")

    column = 2
    if gyro:
        ax = fig.add_subplot(top[0, 2])
        for i in range(3):
            draw.plot(ax, "gyro%d_deg_s" % (i + 1), gyro["t_min"], gyro["gyro_deg_s"][i], t_lim,
                      markers_only=True, marker=".", markersize=2.0, color=COMPONENT_COLOURS[i], alpha=0.55)
            draw.plot(ax, "gyro_model%d_deg_s" % (i + 1), gyro["t_min"], gyro["model_deg_s"][i], t_lim,
                      color=COMPONENT_COLOURS[i], linewidth=0.9,
                      label="ω%s RMS %.3g deg/s" % (SUBSCRIPT[i + 1], gyro["rms_deg_s"][i]))
        ax.set_ylabel("angular velocity in D (deg/s)")
        _title_and_legend(ax, "Gyro − bias (dots) vs reconstructed ω (lines)" +
                          ("" if gyro["independent"] else ", gyro fitted"), legend=False)
        ax.legend(loc="upper right", frameon=True, framealpha=0.8, handlelength=1.2, borderaxespad=0.3,
                  fontsize=7.5)
        column = 3

    ax = fig.add_subplot(top[0, column])
    draw.plot(ax, "delta_deg", t, series["delta_deg"], t_lim, color="#7f3f98")
    ax.set_ylabel("δ (deg)")
    ax.set_ylim(-2, 182)
    ax.set_yticks(range(0, 181, 45))
    _title_and_legend(ax, "Angle δ between the field and the dipole", legend=False)
    for a in fig.axes:
        a.set_xlim(*t_lim)
        a.set_xlabel("t − t₁ (min)")

    left_axes, right_axes = [], []
    for i in range(3):
        n = i + 1
        ax = fig.add_subplot(bottom[i, 0], sharex=left_axes[0] if left_axes else None)
        draw.plot(ax, "measured%d_minus_bias_nT" % n, t, series["measured_minus_bias_nT"][i], t_lim,
                  color="0.45", linewidth=0.6, marker="o", markersize=1.8, markerfacecolor="none",
                  markeredgewidth=0.5, label="measured h%s⁽ⁿ⁾ − Δ%s" % ("ᵢ", "ᵢ") if i == 0 else None)
        draw.plot(ax, "model%d_minus_bias_nT" % n, t, series["model_minus_bias_nT"][i], t_lim,
                  color=COMPONENT_COLOURS[i], linewidth=1.1, label="model ĥᵢ(t)" if i == 0 else None)
        ax.set_ylabel("h%s − Δ%s (nT)" % (SUBSCRIPT[n], SUBSCRIPT[n]))
        left_axes.append(ax)
        ax = fig.add_subplot(bottom[i, 1], sharex=left_axes[0])
        draw.plot(ax, "residual%d_nT" % n, t, series["residual_nT"][i], t_lim, markers_only=True,
                  marker=".", markersize=2.2, color=COMPONENT_COLOURS[i])
        ax.axhline(0.0, color="0.2", linewidth=0.6)
        ax.set_ylabel("h%s residual (nT)" % SUBSCRIPT[n])
        right_axes.append(ax)
    _title_and_legend(left_axes[0], "Measurements minus bias and model, device frame D")
    _title_and_legend(right_axes[0], "Residuals hᵢ⁽ⁿ⁾ − ĥᵢ(tₙ) − Δᵢ", legend=False)
    for axes in (left_axes, right_axes):
        for ax in axes[:-1]:
            ax.tick_params(labelbottom=False)
        axes[-1].set_xlabel("t − t₁ (min)")
        for ax in axes:
            ax.set_xlim(*t_lim)
    # One symmetric residual scale for the three components.
    r_max = 0.0
    for comp in series["residual_nT"]:
        finite = comp[np.isfinite(comp)]
        if len(finite):
            r_max = max(r_max, float(np.max(np.abs(finite))))
    if r_max <= 0.0:
        r_max = 1.0
    for ax in right_axes:
        ax.set_ylim(-1.08 * r_max, 1.08 * r_max)

    if series["banner"]:
        fig.patches.append(Rectangle((0.0, 1.0 - banner_h), 1.0, banner_h, transform=fig.transFigure,
                                     facecolor=BANNER_COLOUR, edgecolor="none", zorder=0))
        fig.text(0.5, 1.0 - 0.5 * banner_h, "\n".join(textwrap.wrap(series["banner"], width=150)),
                 ha="center", va="center", color="white", fontsize=13, fontweight="bold", parse_math=False)
    title = series["title"]
    fig.suptitle(title, fontsize=11.5, y=title_top, va="top", parse_math=False)
    if series["diagnostics_text"]:
        lines_above = title.count("\n") + 1
        y = title_top - (0.2 * lines_above + 0.02) / FIGURE_SIZE_IN[1]
        colour = BANNER_COLOUR if series["verdict"] == "suspect" else (
            GOOD_COLOUR if series["verdict"] == "good" else "black")
        fig.text(0.5, y, series["diagnostics_text"], ha="center", va="top", fontsize=10.5, color=colour,
                 fontweight="bold" if series["verdict"] == "suspect" else "normal", parse_math=False)
    return fig, draw


def draw_correlation(Figure, series):
    labels = series["parameter_order"]
    k = len(labels)
    c = np.array([[np.nan if v is None else float(v) for v in row] for row in series["correlation"]], dtype=float)
    fig = Figure(figsize=CORRELATION_SIZE_IN, dpi=FIGURE_DPI)
    ax = fig.add_subplot()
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
            text = "—" if not np.isfinite(v) else ("%.2f" % v).replace("-", "−")
            ax.text(j, i, text, ha="center", va="center", fontsize=font,
                    color="white" if np.isfinite(v) and abs(v) > 0.6 else "black")
    bar = fig.colorbar(image, ax=ax, fraction=0.046, pad=0.03)
    bar.set_label("correlation coefficient")
    heading = "Parameter correlation matrix\n" + series["title"].split("\n")[0]
    ax.set_title(heading, fontsize=9.5, color=BANNER_COLOUR if series["banner"] else "black", parse_math=False)
    if series["banner"]:
        fig.text(0.5, 0.995, textwrap.shorten(series["banner"], width=95, placeholder=" …"), ha="center",
                 va="top", color="white", fontsize=9, fontweight="bold", parse_math=False,
                 bbox={"facecolor": BANNER_COLOUR, "edgecolor": "none", "boxstyle": "square,pad=0.3"})
    fig.subplots_adjust(left=0.1, right=0.9, top=0.86 if series["banner"] else 0.88, bottom=0.06)
    return fig


def drawn_texts(fig):
    """Every visible, non-empty text of a drawn figure, with its colour."""
    from matplotlib.colors import to_hex
    from matplotlib.text import Text
    out = []
    for t in fig.findobj(Text):
        if t.get_visible() and t.get_text().strip():
            entry = {"text": t.get_text(), "color": to_hex(t.get_color()), "fontweight": str(t.get_fontweight())}
            box = t.get_bbox_patch()
            if box is not None:
                entry["background"] = to_hex(box.get_facecolor())
            out.append(entry)
    return out


def _temporary_next_to(path):
    """A new temporary file in the directory of `path`, with the permissions a plain open() would
    give (mkstemp makes it 0600)."""
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=directory)
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)
    return fd, tmp


def save_atomically(fig, path, fmt, dpi=FIGURE_DPI, **kwargs):
    fd, tmp = _temporary_next_to(path)
    try:
        with os.fdopen(fd, "wb") as f:
            fig.savefig(f, format=fmt, dpi=dpi, **kwargs)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def save_png(fig, path):
    """Renders `fig` on its Agg canvas and writes the RGBA buffer with PIL (what savefig does,
    without its second pass over the figure's layout), atomically."""
    from PIL import Image
    fig.canvas.draw()
    width, height = fig.canvas.get_width_height()
    image = Image.frombuffer("RGBA", (width, height), fig.canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
    info = None
    try:
        from PIL import PngImagePlugin
        info = PngImagePlugin.PngInfo()
        info.add_text("Software", "magrec_plot.py (matplotlib)")
    except ImportError:
        pass
    fd, tmp = _temporary_next_to(path)
    try:
        with os.fdopen(fd, "wb") as f:
            image.save(f, format="png", compress_level=PNG_COMPRESS_LEVEL, pnginfo=info,
                       dpi=(FIGURE_DPI, FIGURE_DPI))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def save_correlation(Figure, FigureCanvasAgg, series, path):
    """correlation.png; returns the texts drawn."""
    cfig = draw_correlation(Figure, series)
    FigureCanvasAgg(cfig)
    save_png(cfig, path)
    TIMER.mark("correlation.png")
    return drawn_texts(cfig)


def _install_fast_pdf_markers():
    """matplotlib's PDF renderer writes each marker of a curve through its generic, per-value
    output() (about 15 us a marker: 0.1-0.2 s of the bundled example's fit.pdf, the longest
    path of the figures). This draw_markers writes the same operators, a gsave, one "1 0 0 1 dx
    dy cm /Marker Do" per marker inside the page and a grestore, formatted in one pass. The
    offsets are differences of positions rounded to 1e-4 pt, so they do not accumulate
    rounding. Where the renderer's internals are not those of matplotlib 3.6 (Debian 12), or a
    path has curves, matplotlib's own method draws."""
    from matplotlib.backends import backend_pdf
    from matplotlib.path import Path
    renderer = getattr(backend_pdf, "RendererPdf", None)
    if renderer is None or getattr(renderer, "_magrec_fast_markers", False):
        return
    needed = (hasattr(renderer, "check_gc"), hasattr(backend_pdf, "PdfFile")
              and hasattr(backend_pdf.PdfFile, "markerObject"), hasattr(backend_pdf, "pdfRepr"),
              hasattr(backend_pdf, "Op") and hasattr(backend_pdf.Op, "use_xobject"))
    if not all(needed):
        return
    original = renderer.draw_markers
    op, pdf_repr = backend_pdf.Op, backend_pdf.pdfRepr
    line_codes = (Path.MOVETO, Path.LINETO)

    def draw_markers(self, gc, marker_path, marker_trans, path, trans, rgbFace=None):
        uses = len(path)
        if (len(marker_path) * uses < len(marker_path) + uses + 5
                or (path.codes is not None and not np.isin(path.codes, line_codes).all())):
            return original(self, gc, marker_path, marker_trans, path, trans, rgbFace)
        self.check_gc(gc, rgbFace)
        try:
            marker = self.file.markerObject(marker_path, marker_trans, gc.fill(rgbFace), gc.stroke(),
                                            self.gc._linewidth, gc.get_joinstyle(), gc.get_capstyle())
        except (AttributeError, TypeError):  # another matplotlib: only graphics state written so far
            return original(self, gc, marker_path, marker_trans, path, trans, rgbFace)
        xy = np.asarray(trans.transform(path.vertices), dtype=float)
        width, height = self.file.width * 72, self.file.height * 72
        with np.errstate(invalid="ignore"):
            inside = (np.isfinite(xy).all(axis=1) & (xy[:, 0] >= 0) & (xy[:, 0] <= width)
                      & (xy[:, 1] >= 0) & (xy[:, 1] <= height))
        offsets = np.diff(np.round(xy[inside], 4), axis=0, prepend=np.zeros((1, 2)))
        tail = b" %s %s %s\n" % (pdf_repr(op.concat_matrix), pdf_repr(marker), pdf_repr(op.use_xobject))
        self.file.output(op.gsave)
        self.file.write(b"".join(b"1 0 0 1 %.4f %.4f%s" % (dx, dy, tail) for dx, dy in offsets.tolist()))
        self.file.output(op.grestore)

    renderer.draw_markers = draw_markers
    renderer._magrec_fast_markers = True


def save_pdf(fig, pdf_path):
    """fit.pdf, all vector: the curves are already decimated, and rasterising them measured
    slower (matplotlib renders a full-page buffer for each rasterised curve)."""
    if not os.environ.get("MAGREC_PLOT_MPL_MARKERS"):  # set: matplotlib's own PDF markers, for comparison
        _install_fast_pdf_markers()
    save_atomically(fig, pdf_path, "pdf", metadata={"Creator": "magrec_plot.py"})
    TIMER.mark("fit.pdf")
    return True


class Background:
    """Runs a function in a forked child while the parent goes on (fit.pdf and correlation.png
    while the parent draws fit.png: two cores, about half the wall time), or inline where fork is
    not available or MAGREC_PLOT_NO_FORK is set. The function's JSON-able result comes back
    through a pipe; wait() returns (result, None) or (None, error message)."""

    def __init__(self, function):
        self.pid = None
        self.result, self.error = None, None
        if not hasattr(os, "fork") or os.environ.get("MAGREC_PLOT_NO_FORK"):
            try:
                self.result = function()
            except OSError as e:
                self.error = "cannot write %s: %s" % (e.filename or "output", e.strerror or e)
            return
        sys.stdout.flush()
        sys.stderr.flush()
        self.read_fd, write_fd = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: run, report through the pipe, leave without the parent's exit handlers
            code = 1
            try:
                os.close(self.read_fd)
                TIMER.rows = []
                TIMER.last = (time.process_time(), time.perf_counter())
                try:
                    message = json.dumps({"result": _json_safe(function())})
                    code = 0
                except OSError as e:
                    message = json.dumps({"error": "cannot write %s: %s" % (e.filename or "output",
                                                                           e.strerror or e)})
                except BaseException as e:  # reported to the parent, which exits 3
                    message = json.dumps({"error": "%s: %s" % (type(e).__name__, e)})
                TIMER.report("(child %d) " % os.getpid())
                sys.stderr.flush()
                data = message.encode("utf-8")
                while data:
                    data = data[os.write(write_fd, data):]
            finally:
                os._exit(code)
        os.close(write_fd)
        self.pid = pid

    def wait(self):
        if self.pid is None:
            return self.result, self.error
        chunks = []
        while True:
            chunk = os.read(self.read_fd, 65536)
            if not chunk:
                break
            chunks.append(chunk)
        os.close(self.read_fd)
        _, status = os.waitpid(self.pid, 0)
        self.pid = None
        try:
            answer = json.loads(b"".join(chunks).decode("utf-8"))
        except ValueError:
            answer = {}
        if os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0 and "result" in answer:
            return answer["result"], None
        return None, answer.get("error") or "the writer of fit.pdf ended with status %d" % status


def _json_safe(obj):
    """The object with numpy arrays as lists and non-finite floats replaced by None (JSON null),
    so the file is strict JSON."""
    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return _json_safe(obj.item())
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

def decimate_json(in_path, out_path):
    """--decimate-json: runs envelope_indices on {"x", "y", "x_range", "columns", "jump"} (y may
    hold nulls) and writes {"indices": [...]}; for the tests of the decimation."""
    with open(in_path, "r", encoding="utf-8") as f:
        spec = json.load(f)
    x = np.array(spec["x"], dtype=np.float64)
    y = np.array([np.nan if v is None else v for v in spec["y"]], dtype=np.float64)
    keep = envelope_indices(x, y, spec["x_range"][0], spec["x_range"][1], int(spec["columns"]), spec.get("jump"))
    write_json_atomically({"indices": keep}, out_path)
    return 0


def read_gyro(report, motion_dir):
    """The gyro table when report.json has "gyro_check" and gyro-check.csv is beside motion.csv."""
    if report["gyro_check"] is None:
        return None
    path = os.path.join(motion_dir, "gyro-check.csv")
    if not os.path.isfile(path):
        print("magrec_plot: note: report.json has \"gyro_check\" but %s does not exist; no gyro panel" % path,
              file=sys.stderr)
        return None
    return read_table(path, GYRO_COLUMNS, report["t1_s"])


TREND_PARAMETERS = (("lambda", "λ = I₁/I₃", ""), ("mu", "μ = (I₂ − I₃)/I₁", ""),
                    ("gamma_rad", "γ", "rad"), ("alpha_rad", "α", "rad"), ("beta_rad", "β", "rad"),
                    ("p1", "p₁", "seed units"), ("p2", "p₂", "seed units"),
                    ("p3", "p₃", "seed units"), ("sigma_nT", "σ of the fit", "nT"))


def read_sessions_csv(path):
    """sessions.csv of `magrec batch`: a list of dicts (strings), one per session."""
    import csv
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except OSError as e:
        raise InputProblem("%s: cannot read: %s" % (path, e.strerror))


def _sigma_column(column):
    head, sep, unit = column.partition("_")
    return head + "_sigma" + (sep + unit if sep else "")


def draw_trends(sessions_csv, png_path):
    """trends.png: each parameter with its σ bars against the session's start time (UTC)."""
    import datetime
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    rows = [r for r in read_sessions_csv(sessions_csv) if r.get("t1")]
    if not rows:
        raise InputProblem("%s: no session has a result to plot" % sessions_csv)
    times = [datetime.datetime.strptime(r["t1"][:19], "%Y-%m-%dT%H:%M:%S") for r in rows]
    fig = Figure(figsize=(11.0, 12.0), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(TREND_PARAMETERS), 1, sharex=True)
    for ax, (column, label, unit) in zip(axes, TREND_PARAMETERS):
        for good in (True, False):
            xs, ys, es = [], [], []
            for t, r in zip(times, rows):
                if (r.get("verdict") == "good") != good or not r.get(column):
                    continue
                xs.append(t)
                ys.append(float(r[column]))
                sigma = r.get(_sigma_column(column)) if column != "sigma_nT" else ""
                es.append(float(sigma) if sigma else 0.0)
            if xs:
                ax.errorbar(xs, ys, yerr=es, fmt="o" if good else "x", ms=4, capsize=2,
                            color="tab:blue" if good else "tab:red",
                            label="good" if good else "suspect / not converged")
        ax.set_ylabel(label + ("\n[%s]" % unit if unit else ""), fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    axes[0].set_title("magrec batch: %d sessions, %s to %s UTC (bars: 1σ)"
                      % (len(rows), times[0].isoformat(" "), times[-1].isoformat(" ")), fontsize=9)
    axes[-1].set_xlabel("session start t₁ (UTC)")
    fig.autofmt_xdate()
    tmp = png_path + ".tmp.png"
    fig.savefig(tmp)
    os.replace(tmp, png_path)
    return png_path


def main(argv):
    parser = argparse.ArgumentParser(
        prog="magrec_plot.py",
        description="Draw the seed's figure (fit.png, fit.pdf) and correlation.png of a magrec result.")
    parser.add_argument("dir", nargs="?", help="result directory with report.json and motion.csv")
    parser.add_argument("--out-prefix", default=None,
                        help="prefix of the output files (default DIR/): writes PREFIXfit.png, "
                             "PREFIXfit.pdf, PREFIXcorrelation.png")
    parser.add_argument("--dump-series", metavar="FILE.json", default=None,
                        help="also write the plotted arrays to FILE.json")
    parser.add_argument("--dump-texts", metavar="FILE.json", default=None,
                        help="also write the texts drawn on each figure to FILE.json")
    parser.add_argument("--timing", action="store_true",
                        help="print the time (CPU and wall) of each phase to standard error")
    parser.add_argument("--trends", nargs=2, metavar=("SESSIONS.csv", "OUT.png"), default=None,
                        help="draw trends.png of a `magrec batch` summary instead of a result's figures")
    parser.add_argument("--decimate-json", nargs=2, metavar=("IN.json", "OUT.json"), default=None,
                        help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if np is None:
        print("magrec_plot: error: numpy is not installed; install matplotlib and numpy with "
              "`apt-get install python3-matplotlib`", file=sys.stderr)
        return EXIT_NO_MATPLOTLIB
    if args.decimate_json:
        return decimate_json(*args.decimate_json)
    if args.trends:
        try:
            print(draw_trends(*args.trends))
        except InputProblem as e:
            print("magrec_plot: error: %s" % e, file=sys.stderr)
            return EXIT_BAD_INPUT
        except ImportError:
            print("magrec_plot: error: matplotlib is not installed; install it with "
                  "`apt-get install python3-matplotlib`", file=sys.stderr)
            return EXIT_NO_MATPLOTLIB
        except OSError as e:
            print("magrec_plot: error: cannot write %s: %s" % (args.trends[1], e.strerror or e), file=sys.stderr)
            return EXIT_FAILURE
        return 0
    TIMER.enabled = args.timing
    TIMER.mark("python and numpy start")
    if args.dir is None:
        parser.error("the result directory DIR is required")

    prefix = args.out_prefix if args.out_prefix is not None else os.path.join(args.dir, "")
    try:
        report = read_report(os.path.join(args.dir, "report.json"))
        motion = read_motion(os.path.join(args.dir, "motion.csv"), report["t1_s"])
        gyro = read_gyro(report, args.dir)
        TIMER.mark("read the inputs")
    except InputProblem as e:
        print("magrec_plot: error: %s" % e, file=sys.stderr)
        return EXIT_BAD_INPUT
    if len(motion["t_min"]) != report["N"]:
        print("magrec_plot: warning: motion.csv has %d rows, report.json says N = %d"
              % (len(motion["t_min"]), report["N"]), file=sys.stderr)
    series = build_series(report, motion, gyro)
    TIMER.mark("series")

    try:
        import matplotlib
        matplotlib.use("Agg")
        from matplotlib.figure import Figure
        from matplotlib.backends.backend_agg import FigureCanvasAgg
    except ImportError:
        print("magrec_plot: error: matplotlib is not installed; install it with "
              "`apt-get install python3-matplotlib`", file=sys.stderr)
        return EXIT_NO_MATPLOTLIB
    TIMER.mark("import matplotlib")

    written = []
    texts = {}
    try:
        out_dir = os.path.dirname(os.path.abspath(prefix + "fit.png"))
        if not os.path.isdir(out_dir):
            print("magrec_plot: error: output directory does not exist: %s" % out_dir, file=sys.stderr)
            return EXIT_BAD_INPUT
        _style(matplotlib)
        fig, drawer = draw_fit(Figure, series)
        FigureCanvasAgg(fig)
        TIMER.mark("lay out fit (decimate)")
        pdf_path = prefix + "fit.pdf"
        correlation_path = None
        if series["correlation"] is not None and len(series["parameter_order"]) > 0:
            correlation_path = prefix + "correlation.png"
        else:
            print("magrec_plot: note: report.json has no correlation matrix; correlation.png not written",
                  file=sys.stderr)
        # Three independent pieces of work: fit.pdf and correlation.png in forked children, fit.png
        # here (on the two cores of the target machine, the wall time of the longest of them).
        children = [(pdf_path, Background(lambda: save_pdf(fig, pdf_path)))]
        if correlation_path is not None:
            children.append((correlation_path, Background(
                lambda: save_correlation(Figure, FigureCanvasAgg, series, correlation_path))))
        TIMER.mark("fork")
        path = prefix + "fit.png"
        results = {}
        try:
            save_png(fig, path)
            TIMER.mark("fit.png")
            texts["fit"] = drawn_texts(fig)
        finally:
            for name, child in children:
                results[name] = child.wait()
        TIMER.mark("wait for the children")
        for name, (_, error) in results.items():
            if error is not None:
                print("magrec_plot: error: %s: %s" % (name, error), file=sys.stderr)
                return EXIT_FAILURE
        if correlation_path is not None:
            texts["correlation"] = results[correlation_path][0]
        written = [path, pdf_path] + ([correlation_path] if correlation_path else [])
        if args.dump_series:
            series["figure_size_in"] = list(FIGURE_SIZE_IN)
            series["dpi"] = FIGURE_DPI
            series["files"] = written
            series["displayed"] = drawer.displayed
            write_json_atomically(series, args.dump_series)
        if args.dump_texts:
            texts["banner"] = ({"text": series["banner"], "background": BANNER_COLOUR}
                               if series["banner"] else None)
            texts["verdict"] = series["verdict"]
            write_json_atomically(texts, args.dump_texts)
    except OSError as e:
        print("magrec_plot: error: cannot write %s: %s" % (e.filename or "output", e.strerror or e), file=sys.stderr)
        return EXIT_FAILURE
    TIMER.mark("dumps")
    TIMER.report()
    for path in written:
        print(path)
    return 0


def wait_for_request():
    """--wait-for-request: `magrec fit` starts the script while it fits. numpy, matplotlib (with
    the PDF backend, ~0.09 s of fontTools) and the font load now, off the figures' critical
    path; then one line on stdin, a JSON list of the arguments main() would have had, makes the
    script draw. End of input without one means there is nothing to draw (exit 0)."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        from matplotlib import font_manager
        from matplotlib.figure import Figure  # noqa: F401  (main() imports it again, from the cache)
        from matplotlib.backends import backend_agg, backend_pdf  # noqa: F401
        font_manager.get_font(font_manager.findfont("DejaVu Sans"))
    except ImportError:
        pass  # main() says so when it is asked to draw
    line = sys.stdin.readline()
    if not line.strip():
        return 0
    try:
        argv = json.loads(line)
        if not isinstance(argv, list) or not all(isinstance(a, str) for a in argv):
            raise ValueError("not a list of strings")
    except ValueError as e:
        print("magrec_plot: error: the request on stdin is not a JSON list of arguments: %s" % e, file=sys.stderr)
        return EXIT_BAD_INPUT
    TIMER.last = (time.process_time(), time.perf_counter())
    return main(argv)


if __name__ == "__main__":
    if sys.argv[1:] == ["--wait-for-request"]:
        sys.exit(wait_for_request())
    sys.exit(main(sys.argv[1:]))
