#!/usr/bin/env python3
"""Writes the malformed-input corpus of tests/data/bad/ (and its good companions in good/) from the
AIST example session (examples/aist-2013-05-16/session). Run from anywhere; deterministic output.
Units as in the formats: measurements in nT (device frame), TLE in its own units, JSON rad / rad/s."""
import json, os, random

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
SESSION = os.path.join(ROOT, "examples", "aist-2013-05-16", "session")

def read(path):
    with open(path, "rb") as f:
        return f.read()

def write(name, data):
    if isinstance(data, str):
        data = data.encode("utf-8")
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data)

csv_lines = read(os.path.join(SESSION, "measurements.csv")).decode().splitlines()
header, rows = csv_lines[0], csv_lines[1:]
SHORT = 300  # rows of the short good session: enough for the unit check, fast to fit
short = rows[:SHORT]
tle_text = read(os.path.join(SESSION, "satellite.tle")).decode()
tle = tle_text.splitlines()
truth = json.loads(read(os.path.join(SESSION, "truth.json")))
truth.pop("states", None)

def csv(rows_, hdr=header, eol="\n"):
    return eol.join([hdr] + rows_) + eol

def scale_rows(rows_, factor):
    out = []
    for r in rows_:
        t, *h = r.split(",")
        out.append(",".join([t] + ["%.6g" % (float(x) * factor) for x in h]))
    return out

def with_field(rows_, k, column, value):
    out = list(rows_)
    parts = out[k].split(",")
    parts[column] = value
    out[k] = ",".join(parts)
    return out

# ---- good companions
write("good/short.csv", csv(short))
write("good/satellite.tle", tle_text)
write("good/truth.json", json.dumps(truth, indent=1) + "\n")

# ---- measurements CSV
rng = random.Random(20130516)
write("csv-empty.csv", "")
write("csv-binary-garbage.csv", bytes(rng.randrange(256) for _ in range(2048)))
write("csv-header-only.csv", header + "\n")
write("csv-crlf.csv", csv(short, eol="\r\n"))
write("csv-bom.csv", b"\xef\xbb\xbf" + csv(short).encode())
write("csv-1e400.csv", csv(with_field(short, 10, 2, "1e400")))
write("csv-huge-values.csv", csv(scale_rows(short, 1e20)))
write("csv-nan.csv", csv(with_field(short, 10, 1, "NaN")))
write("csv-inf.csv", csv(with_field(short, 10, 3, "-inf")))
dup = list(short); dup.insert(11, short[10])
write("csv-duplicated-time.csv", csv(dup))
dec = list(short); dec[20], dec[21] = dec[21], dec[20]
write("csv-decreasing-time.csv", csv(dec))
def plus_year(row):
    t, rest = row.split(",", 1)
    return t.replace("2013-", "2014-", 1) + "," + rest
write("csv-clock-jump-year-one-row.csv", csv(short[:150] + [plus_year(short[150])] + short[151:]))
write("csv-clock-jump-year.csv", csv(short[:150] + [plus_year(r) for r in short[150:]]))
write("csv-missing-column.csv", csv([r.rsplit(",", 1)[0] for r in short], hdr="time,h1,h2"))
write("csv-extra-column.csv", csv([r + ",21.5" for r in short], hdr=header + ",temperature_C"))
write("csv-short-row.csv", csv(short[:40] + [short[40].rsplit(",", 1)[0]] + short[41:]))
write("csv-long-row.csv", csv(short[:40] + [short[40] + ",7"] + short[41:]))
write("csv-tesla.csv", csv(scale_rows(short, 1e-9)))
write("csv-gauss.csv", csv(scale_rows(short, 1e-5)))
write("csv-microtesla.csv", csv(scale_rows(short, 1e-3)))
write("csv-four-samples.csv", csv(short[:4]))
write("csv-one-sample.csv", csv(short[:1]))
write("csv-bad-time.csv", csv(with_field(short, 5, 0, "16/05/2013 20:25:54")))
write("csv-leap-second.csv", csv(with_field(short, 5, 0, "2013-05-16T23:59:60.000Z")))
write("csv-text-in-number.csv", csv(with_field(short, 7, 2, "12O34.5")))
write("csv-nul-bytes.csv", csv(short[:30]).encode().replace(b"\n2013-05-16T20:27", b"\n\x00\x00013-05-16T20:27", 1))

# ---- TLE (with the good short CSV)
write("tle-empty.tle", "")
write("tle-binary-garbage.tle", bytes(rng.randrange(256) for _ in range(512)))
write("tle-line-missing.tle", tle[0] + "\n" + tle[1] + "\n")
write("tle-only-line2.tle", tle[2] + "\n")
write("tle-crlf.tle", "\r\n".join(tle) + "\r\n")
write("tle-bom.tle", b"\xef\xbb\xbf" + tle_text.encode())
l1 = tle[1]
write("tle-bad-checksum.tle", "\n".join([tle[0], l1[:68] + str((int(l1[68]) + 1) % 10), tle[2]]) + "\n")
write("tle-truncated-line.tle", "\n".join([tle[0], l1[:60], tle[2]]) + "\n")
write("tle-swapped-lines.tle", "\n".join([tle[0], tle[2], tle[1]]) + "\n")
def checksum(line):
    return sum(int(c) if c.isdigit() else (1 if c == "-" else 0) for c in line[:68]) % 10
def fix(line):
    return line[:68] + str(checksum(line))
old = fix(l1[:18] + "09136.50000000" + l1[32:])  # epoch 2009, four years before the session
write("tle-epoch-years-away.tle", "\n".join([tle[0], old, tle[2]]) + "\n")
l2 = tle[2]
write("tle-zero-mean-motion.tle", "\n".join([tle[0], l1, fix(l2[:52] + " 0.00000000" + l2[63:])]) + "\n")

# ---- --initial JSON (with the good short CSV and TLE)
tj = json.dumps(truth, indent=1)
write("json-empty.json", "")
write("json-binary-garbage.json", bytes(rng.randrange(256) for _ in range(512)))
write("json-truncated.json", tj[: len(tj) // 2])
write("json-nan.json", tj.replace('"value": 1.226', '"value": NaN', 1))
write("json-1e400.json", tj.replace('"value": 1.226', '"value": 1e400', 1))
t2 = json.loads(tj); t2.pop("initial_state")
write("json-no-initial-state.json", json.dumps(t2, indent=1))
t3 = json.loads(tj); t3["parameters"]["lambda"]["value"] = "1.226"
write("json-string-number.json", json.dumps(t3, indent=1))
t4 = json.loads(tj); t4["initial_state"]["quaternion"] = t4["initial_state"]["quaternion"][:3]
write("json-quaternion-3.json", json.dumps(t4, indent=1))
t5 = json.loads(tj); t5["initial_state"]["quaternion"] = [0, 0, 0, 0]
write("json-zero-quaternion.json", json.dumps(t5, indent=1))
t6 = json.loads(tj); t6["initial_state"]["t1"] = "2013-05-16T21:00:00.000Z"
write("json-t1-mismatch.json", json.dumps(t6, indent=1))
t7 = json.loads(tj); t7["parameters"]["lambda"]["value"] = -1.0
write("json-nonphysical-lambda.json", json.dumps(t7, indent=1))

# ---- CASE.toml of `magrec simulate` (inline TLE, short span)
case = """[satellite]
tle = \"\"\"
%s
\"\"\"
[session]
t1 = "2013-05-16T20:25:29Z"
span_min = 10.0
steps_s = [10.0]
seed = 1
[truth]
lambda = 1.226
mu = 0.306
gamma = 0.024
alpha = 0.160
beta = -0.191
p1 = 4.0e-5
p2 = -2.5e-5
p3 = 6.0e-5
omega_rad_s = [0.020, -0.035, 0.050]
quaternion = [0.502519, 0.301511, -0.703526, 0.402015]
[noise]
sigma_nT = 817.0
""" % tle_text.strip()
write("good/case.toml", case)
write("case-empty.toml", "")
write("case-binary-garbage.toml", bytes(rng.randrange(256) for _ in range(512)))
write("case-toml-syntax.toml", case.replace("lambda = 1.226", "lambda = = 1.226"))
write("case-unknown-key.toml", case.replace("mu = 0.306", "mu = 0.306\nlambda_typo = 3"))
write("case-negative-span.toml", case.replace("span_min = 10.0", "span_min = -10.0"))
write("case-zero-quaternion.toml", case.replace("[0.502519, 0.301511, -0.703526, 0.402015]", "[0.0, 0.0, 0.0, 0.0]"))
write("case-nan.toml", case.replace("sigma_nT = 817.0", "sigma_nT = nan"))
write("case-crlf.toml", case.replace("\n", "\r\n"))
write("case-tle-file-missing.toml", case.split("[session]")[0].replace(case.split("[session]")[0], '[satellite]\ntle_file = "no-such-file.tle"\n') + "[session]" + case.split("[session]")[1])
write("case-nonphysical-mu.toml", case.replace("mu = 0.306", "mu = 1.5"))

# ---- FIT.toml
write("fit-unknown-key.toml", "[fit]\nmax_iteration = 5\n")
write("fit-bad-gravity.toml", "[environment]\ngravity = \"wgs99\"\n")
write("fit-negative-threads.toml", "[fit]\nthreads = -2\n")
write("fit-binary-garbage.toml", bytes(rng.randrange(256) for _ in range(256)))

# ---- telemetry dialects (issue 16): accepted with or without options, or refused with words
def retime(rows_, fn):
    out = []
    for r in rows_:
        t, rest = r.split(",", 1)
        out.append(fn(t) + "," + rest)
    return out
import datetime as _dt
def as_dt(t):
    return _dt.datetime.strptime(t, "%Y-%m-%dT%H:%M:%S.%fZ").replace(tzinfo=_dt.timezone.utc)
write("csv-semicolon.csv", csv([r.replace(",", ";") for r in short], hdr="time;h1;h2;h3"))
write("csv-semicolon-decimal-comma.csv", csv([r.replace(",", ";").replace(".", ",").replace(",000Z", ".000Z") for r in short], hdr="time;h1;h2;h3"))
write("csv-tab.csv", csv([r.replace(",", "\t") for r in short], hdr="time\th1\th2\th3"))
write("csv-whitespace.csv", csv(["  ".join(r.split(",")) for r in short], hdr="time   h1   h2   h3"))
write("csv-header-bxbybz.csv", csv(short, hdr="time,Bx,By,Bz"))
write("csv-header-upper.csv", csv(short, hdr="TIME,H1,H2,H3"))
write("csv-header-unit-suffix.csv", csv(short, hdr="time,h1 [nT],h2 [nT],h3 [nT]"))
write("csv-header-unit-suffix-uT.csv", csv(scale_rows(short, 1e-3), hdr="time,h1 [uT],h2 [uT],h3 [uT]"))
write("csv-unix-seconds.csv", csv(retime(short, lambda t: "%.3f" % as_dt(t).timestamp())))
write("csv-basic-iso.csv", csv(retime(short, lambda t: as_dt(t).strftime("%Y%m%dT%H%M%S.%fZ"))))
write("csv-year-day.csv", csv(retime(short, lambda t: as_dt(t).strftime("%Y-%jT%H:%M:%S.%fZ"))))
write("csv-cr-only.csv", csv(short, eol="\r"))
write("csv-mapped-columns-mG.csv", csv([r + ",1" for r in retime(scale_rows(short, 0.01), lambda t: t)],
                                        hdr="epoch_utc,magnetometer_x,magnetometer_y,magnetometer_z,flag"))
dup2 = list(short); dup2.insert(21, short[20].rsplit(",", 1)[0] + ",12345.0")
write("csv-duplicate-time-different.csv", csv(dup2))
rep = short[:100] + short[90:100] + short[100:]
write("csv-replayed-block.csv", csv(rep))
bad_rows = list(short); bad_rows[30] = bad_rows[30].rsplit(",", 1)[0]; bad_rows[60] = "garbage" + bad_rows[60][7:]
write("csv-skip-bad-rows.csv", csv(bad_rows))
write("csv-no-time-column.csv", csv(short, hdr="when,h1,h2,h3"))
write("csv-scale-factor-2.csv", csv(scale_rows(short, 2.0)))
two = tle[1][:2] + "39134" + tle[1][7:]
two2 = tle[2][:2] + "39134" + tle[2][7:]
write("tle-multi-object.tle", tle_text + "OTHER SAT\n" + fix(two) + "\n" + fix(two2) + "\n")
write("fit-native-datetime.toml", "[fit]\nfrom = 2013-05-16T20:25:29Z\nto = 2013-05-16T21:00:00Z\n")
write("fit-input-section.toml", "[input]\ncolumns = \"time=utc,h1=mag_x,h2=mag_y,h3=mag_z\"\nunits = \"mG\"\n")
write("fit-fix-impossible.toml", "[fit]\nfix = \"mu=2\"\n")
write("case-native-datetime.toml", case.replace('t1 = "2013-05-16T20:25:29Z"', "t1 = 2013-05-16T20:25:29Z"))
write("case-tle-epoch-far.toml", case.replace('t1 = "2013-05-16T20:25:29Z"', 't1 = "2015-05-16T20:25:29Z"'))

# ---- AEM (no command reads AEM: checked in process by the test, command "@parse_aem")
aem = read(os.path.join(ROOT, "tests", "data", "aem", "ccsds_504_0_b_2_figure_g4.aem")).decode()
write("aem-empty.aem", "")
write("aem-binary-garbage.aem", bytes(rng.randrange(256) for _ in range(512)))
write("aem-truncated.aem", aem[: len(aem) // 2])
write("aem-crlf.aem", aem.replace("\n", "\r\n"))
