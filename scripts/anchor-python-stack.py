#!/usr/bin/python3
# A BENCHMARK, NOT A TEST (issue 18 item 5, "the anchor"): the bundled example session fitted by
# the plain Python stack a user would write — python3-sgp4 (TEME), IGRF-14 synthesised in numpy
# from magrec's coefficient file, the seed's equations of rotational motion integrated by
# scipy.integrate.solve_ivp(method='DOP853'), and scipy.optimize.least_squares with a
# finite-difference Jacobian — side by side with magrec's local fit from the same start, in one run
# on one machine. It checks first that both solve the same problem (Φ and the parameters at the
# start and at the solution), then times both and prints the ratios per iteration and per fit.
# Nothing here is asserted; the figures go into docs/performance.md by hand.
#
# Run from the top of the repository, with Debian's python3 (python3-sgp4, -numpy, -scipy):
#     /usr/bin/python3 scripts/anchor-python-stack.py [--out DIR] [--python-fits 1] [--bench-repetitions 5]
# It needs build/bin/magrec and build/bench/magrec_bench (CMake targets magrec_cli, magrec_bench).
#
# The model, as docs/model.md and src/dynamics/rotational_equations.cpp define it:
#   state ω (body, seed units 1e-3 rad/s), Q (body -> TEME, scalar first), time in seed units
#   (1e3 s), position in 1e6 m, field in nT, p in seed units (p_SI = 1000 p_seed);
#   ω1' = μ(ω2ω3 − ν x2x3) + p2h3 − p3h2
#   ω2' = (1−λ)/(1+λμ) (ω3ω1 − ν x3x1) + λ/(1+λμ) (p3h1 − p1h3)
#   ω3' = −(1−λ+λμ)(ω1ω2 − ν x1x2) + λ(p1h2 − p2h1),   ν = 3 μ_E / |x|⁵, x and h in the body frame
#   Q' = ½ Q ∘ (0, ω);  ĥ = A C(Q)ᵀ H_teme with A = Ry(α) Rz(β) Rx(γ).
# The bias is eliminated as in the seed's functional (each component's mean residual removed), so
# the free parameters are magrec's 14: θ (attitude at t1, body rotation vector about the start
# quaternion), ω(t1), p1..p3, λ, μ, γ, α, β.
import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, as magrec's local fit

import argparse
import cProfile
import json
import pstats
import resource
import subprocess
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.optimize import least_squares
from sgp4.api import WGS72, Satrec

EXAMPLE_DIR = "examples/aist-2013-05-16/session"
IGRF_FILE = "data/igrf14coeffs.txt"
IGRF_REFERENCE_RADIUS_KM = 6371.2
EARTH_MU_SEED = 398.6004418  # (1e6 m)^3 / (1e3 s)^2
SEED_TIME_S = 1e3
SEED_LENGTH_KM = 1e3
SEED_RATE_RAD_S = 1e-3
ENVIRONMENT_NODE_STEP_S = 20.0  # as magrec's SessionEnvironment
# magrec's integrator defaults (include/magrec/dynamics/measurement_model.hpp), seed units.
MAGREC_RTOL = 2e-12
MAGREC_ATOL = 2e-14
PARAMETER_NAMES = ["theta1", "theta2", "theta3", "omega1", "omega2", "omega3", "p1", "p2", "p3",
                   "lambda", "mu", "gamma", "alpha", "beta"]
PARAMETER_UNITS = ["rad"] * 3 + ["rad/s"] * 3 + ["seed"] * 3 + ["1", "1"] + ["rad"] * 3


# ---------------------------------------------------------------- time
def parse_utc_ns(text):
    """'YYYY-MM-DDTHH:MM:SS.sssZ' -> integer ns since 1970 (UTC, no leap seconds inside a session)."""
    return np.datetime64(text.strip().rstrip("Z"), "ns").astype(np.int64)


def julian_date_split(t_ns):
    """UTC ns since 1970 -> (JD of the preceding midnight, fraction of the day)."""
    day, ns_of_day = np.divmod(np.asarray(t_ns, dtype=np.int64), 86_400_000_000_000)
    return 2440587.5 + day.astype(float), ns_of_day / 86400e9


def decimal_year(t_ns):
    year = int(str(np.datetime64(int(t_ns), "ns"))[:4])
    start = np.datetime64(f"{year}-01-01", "ns").astype(np.int64)
    end = np.datetime64(f"{year + 1}-01-01", "ns").astype(np.int64)
    return year + (t_ns - start) / (end - start)


def gmst_iau82_rad(jd_midnight, day_fraction):
    """IAU-82 GMST from a split Julian date (UT1 = UTC), as Vallado's gstime."""
    tut1 = ((jd_midnight - 2451545.0) + day_fraction) / 36525.0
    seconds = (86400.0 * np.mod(day_fraction + 0.5, 1.0) + 67310.54841
               + ((-6.2e-6 * tut1 + 0.093104) * tut1 + 8640184.812866) * tut1)
    return np.mod(seconds, 86400.0) * (2.0 * np.pi / 86400.0)


# ---------------------------------------------------------------- inputs
def read_measurements(path):
    """The measurements CSV: time,h1,h2,h3 (nT, device frame) -> (t_ns, h_device_nT (N, 3))."""
    with open(path) as f:
        header = f.readline().strip().split(",")
        assert header[:4] == ["time", "h1", "h2", "h3"], header
        rows = [line.strip().split(",") for line in f if line.strip()]
    t_ns = np.array([parse_utc_ns(r[0]) for r in rows], dtype=np.int64)
    h_device_nT = np.array([[float(v) for v in r[1:4]] for r in rows])
    return t_ns, h_device_nT


def read_tle(path):
    lines = [line.rstrip() for line in open(path) if line.strip()]
    l1 = next(line for line in lines if line.startswith("1 "))
    l2 = next(line for line in lines if line.startswith("2 "))
    return Satrec.twoline2rv(l1, l2, WGS72)  # opsmode 'i', as magrec's default


# ---------------------------------------------------------------- IGRF-14 in numpy
def read_igrf_table(path):
    """IAGA table -> (epochs [yr], g[epoch, n, m], h[...], g_sv[n, m], h_sv) in nT and nT/yr."""
    epochs, rows = None, []
    for line in open(path):
        tok = line.split()
        if not tok or tok[0].startswith("#") or tok[0] == "c/s":
            continue
        if tok[0] == "g/h":
            epochs = np.array([float(v) for v in tok[3:-1]])
            continue
        rows.append(tok)
    n_max = max(int(r[1]) for r in rows)
    g = np.zeros((len(epochs), n_max + 1, n_max + 1))
    h = np.zeros_like(g)
    g_sv = np.zeros((n_max + 1, n_max + 1))
    h_sv = np.zeros_like(g_sv)
    for r in rows:
        n, m = int(r[1]), int(r[2])
        values = np.array([float(v) for v in r[3:]])
        (g if r[0] == "g" else h)[:, n, m] = values[:-1]
        (g_sv if r[0] == "g" else h_sv)[n, m] = values[-1]
    return epochs, g, h, g_sv, h_sv


def igrf_coefficients_at(table, year):
    """Linear interpolation between the 5-year epochs, secular variation after the last."""
    epochs, g, h, g_sv, h_sv = table
    if year >= epochs[-1]:
        return g[-1] + (year - epochs[-1]) * g_sv, h[-1] + (year - epochs[-1]) * h_sv
    i = np.searchsorted(epochs, year, side="right") - 1
    w = (year - epochs[i]) / (epochs[i + 1] - epochs[i])
    return g[i] + w * (g[i + 1] - g[i]), h[i] + w * (h[i + 1] - h[i])


def igrf_field_greenwich_nT(g, h, r_greenwich_km):
    """Internal field B [nT] in Greenwich Cartesian components at positions (K, 3) [km], with
    coefficients g, h (n_max+1, n_max+1) or one set per position (K, n_max+1, n_max+1) [nT]:
    B = −∇V, V = a Σ (a/r)^(n+1) Σ (g cos mφ + h sin mφ) P_n^m(cos θ), Schmidt semi-normalised."""
    n_max = g.shape[-1] - 1
    x, y, z = r_greenwich_km.T
    rho = np.hypot(x, y)
    r = np.hypot(rho, z)
    c, s = z / r, rho / r  # cos, sin of the colatitude
    phi = np.arctan2(y, x)
    # Schmidt semi-normalised P_n^m(cos θ) and dP/dθ by the standard recursions.
    p = np.zeros((n_max + 1, n_max + 1, r.size))
    dp = np.zeros_like(p)
    p[0, 0] = 1.0
    for n in range(1, n_max + 1):
        # sectoral: P_n^n = sqrt((2n−1)/(2n)) sin θ P_{n−1}^{n−1} (factor 1 for n = 1)
        k = 1.0 if n == 1 else np.sqrt((2 * n - 1) / (2 * n))
        p[n, n] = k * s * p[n - 1, n - 1]
        dp[n, n] = k * (c * p[n - 1, n - 1] + s * dp[n - 1, n - 1])
        for m in range(n):
            a = (2 * n - 1) / np.sqrt(n * n - m * m)
            b = np.sqrt((n - 1) ** 2 - m * m) / np.sqrt(n * n - m * m)
            p[n, m] = a * c * p[n - 1, m] - (b * p[n - 2, m] if n >= 2 else 0.0)
            dp[n, m] = a * (c * dp[n - 1, m] - s * p[n - 1, m]) - (b * dp[n - 2, m] if n >= 2 else 0.0)
    b_r = np.zeros_like(r)
    b_theta = np.zeros_like(r)
    b_phi = np.zeros_like(r)
    ratio = IGRF_REFERENCE_RADIUS_KM / r
    for m in range(n_max + 1):
        cm, sm = np.cos(m * phi), np.sin(m * phi)
        for n in range(max(m, 1), n_max + 1):
            rn = ratio ** (n + 2)
            gnm, hnm = g[..., n, m], h[..., n, m]
            cos_part = gnm * cm + hnm * sm
            b_r += (n + 1) * rn * cos_part * p[n, m]
            b_theta -= rn * cos_part * dp[n, m]
            # B_φ = −(1/(r sin θ)) ∂V/∂φ; P_n^m / sin θ is finite (no orbit passes the poles exactly)
            b_phi += rn * m * (gnm * sm - hnm * cm) * p[n, m] / s
    b_rho = b_r * s + b_theta * c
    cl, sl = np.cos(phi), np.sin(phi)
    return np.stack([b_rho * cl - b_phi * sl, b_rho * sl + b_phi * cl, b_r * c - b_theta * s], axis=1)


# ---------------------------------------------------------------- orbit + field along the session
def rotation_z(angle_rad):
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    out = np.zeros(np.shape(angle_rad) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1], out[..., 2, 2] = c, -s, s, c, 1.0
    return out


def environment_teme(satrec, igrf_table, t_ns):
    """SGP4 position [km] and IGRF field [nT] in TEME at the instants t_ns (K,):
    TEME -> Greenwich by GMST (r_teme = Rz(θ) r_G), field synthesised in Greenwich, rotated back."""
    jd, fr = julian_date_split(t_ns)
    r_teme_km = np.empty((t_ns.size, 3))
    for k in range(t_ns.size):
        error, r_km, _ = satrec.sgp4(jd[k], fr[k])
        if error:
            raise RuntimeError(f"SGP4 error {error} at node {k}")
        r_teme_km[k] = r_km
    rz = rotation_z(gmst_iau82_rad(jd, fr))  # Greenwich -> TEME
    r_greenwich_km = np.einsum("kji,kj->ki", rz, r_teme_km)
    # The coefficients at each node's own date, as magrec.
    g, h = (np.array(c) for c in zip(*(igrf_coefficients_at(igrf_table, decimal_year(t)) for t in t_ns)))
    h_teme_nT = np.einsum("kij,kj->ki", rz, igrf_field_greenwich_nT(g, h, r_greenwich_km))
    return r_teme_km, h_teme_nT


def session_environment_spline(satrec, igrf_table, t1_ns, span_s):
    """SGP4 + IGRF on a 20-s grid with margins, interpolated by a cubic spline of
    (x_teme [1e6 m], h_teme [nT]) in seed time (1e3 s since t1)."""
    margin = 6
    count = int(np.ceil(span_s / ENVIRONMENT_NODE_STEP_S)) + 1 + 2 * margin
    node_s = (np.arange(count) - margin) * ENVIRONMENT_NODE_STEP_S
    node_ns = t1_ns + np.round(node_s * 1e9).astype(np.int64)
    r_teme_km, h_teme_nT = environment_teme(satrec, igrf_table, node_ns)
    values = np.hstack([r_teme_km / SEED_LENGTH_KM, h_teme_nT])
    return CubicSpline(node_s / SEED_TIME_S, values, axis=0)


# ---------------------------------------------------------------- rotations
def quaternion_multiply(a, b):
    a0, av, b0, bv = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[a0 * b0 - av @ bv], a0 * bv + b0 * av + np.cross(av, bv)])


def quaternion_from_rotation_vector(theta_rad):
    angle = np.linalg.norm(theta_rad)
    if angle == 0.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[np.cos(0.5 * angle)], np.sin(0.5 * angle) * theta_rad / angle])


def rotation_vector_from_quaternion(q):
    q = q / np.linalg.norm(q) * (1.0 if q[0] >= 0 else -1.0)
    s = np.linalg.norm(q[1:])
    return np.zeros(3) if s == 0.0 else 2.0 * np.arctan2(s, q[0]) * q[1:] / s


def teme_from_body_matrix(q):
    """C(Q) for a unit quaternion (scalar first): v_teme = C(Q) v_body."""
    q0, q1, q2, q3 = q
    return np.array([
        [q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3],
    ])


def body_from_teme_many(q, v):
    """C(Q_k)ᵀ v_k for quaternions (K, 4) and vectors (K, 3)."""
    q0, qv = q[:, :1], q[:, 1:]
    return ((q0 * q0 - np.sum(qv * qv, axis=1, keepdims=True)) * v
            + 2.0 * np.sum(qv * v, axis=1, keepdims=True) * qv - 2.0 * q0 * np.cross(qv, v))


def device_matrix(gamma_rad, alpha_rad, beta_rad):
    """A = Ry(α) Rz(β) Rx(γ): h_device = A h_body."""
    ca, sa, cb, sb, cg, sg = np.cos(alpha_rad), np.sin(alpha_rad), np.cos(beta_rad), np.sin(beta_rad), \
        np.cos(gamma_rad), np.sin(gamma_rad)
    ry = np.array([[ca, 0, sa], [0, 1, 0], [-sa, 0, ca]])
    rz = np.array([[cb, -sb, 0], [sb, cb, 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, cg, -sg], [0, sg, cg]])
    return ry @ rz @ rx


# ---------------------------------------------------------------- the seed's equations
def rotational_rhs_seed(tau_seed, y, lam, mu, p_seed, environment):
    """dy/dτ for y = (ω [1e-3 rad/s], Q), τ in 1e3 s, with gravity-gradient and dipole torques."""
    env = environment(tau_seed)
    x_teme_Mm, h_teme_nT = env[:3], env[3:]
    w, q = y[:3], y[3:]
    body_from_teme = teme_from_body_matrix(q).T  # Q is integrated unnormalised, as in magrec
    x = body_from_teme @ x_teme_Mm
    h = body_from_teme @ h_teme_nT
    r2 = x_teme_Mm @ x_teme_Mm
    nu = 3.0 * EARTH_MU_SEED / (r2 * r2 * np.sqrt(r2))
    d = 1.0 + lam * mu
    p1, p2, p3 = p_seed
    return np.array([
        mu * (w[1] * w[2] - nu * x[1] * x[2]) + p2 * h[2] - p3 * h[1],
        (1.0 - lam) / d * (w[2] * w[0] - nu * x[2] * x[0]) + lam / d * (p3 * h[0] - p1 * h[2]),
        -(1.0 - lam + lam * mu) * (w[0] * w[1] - nu * x[0] * x[1]) + lam * (p1 * h[1] - p2 * h[0]),
        -0.5 * (q[1] * w[0] + q[2] * w[1] + q[3] * w[2]),
        0.5 * (q[0] * w[0] + q[2] * w[2] - q[3] * w[1]),
        0.5 * (q[0] * w[1] + q[3] * w[0] - q[1] * w[2]),
        0.5 * (q[0] * w[2] + q[1] * w[1] - q[2] * w[0]),
    ])


class Problem:
    """The session and the model: residuals with the bias eliminated, as a function of the 14
    parameters x = (θ [rad], ω(t1) [rad/s], p [seed], λ, μ, γ, α, β [rad])."""

    def __init__(self, times_s, h_device_nT, environment, q_reference, tolerances):
        self.times_s = times_s
        self.tau_seed = times_s / SEED_TIME_S
        self.h_device_nT = h_device_nT
        self.environment = environment
        self.h_teme_at_samples_nT = environment(self.tau_seed)[:, 3:]
        self.q_reference = q_reference / np.linalg.norm(q_reference)
        self.tolerances = tolerances
        self.integrations = 0
        self.rhs_calls = 0
        self.steps = 0

    def integrator_tolerances(self, omega_seed):
        """magrec weighs the error by the norms of the ω and Q blocks (sk = atol + rtol|ω|, atol +
        rtol|Q|); solve_ivp weighs each component (atol_i + rtol |y_i|). 'matched' mimics the norms:
        atol_i = atol + rtol |ω(t1)| (ω), atol + rtol (Q), with rtol at solve_ivp's floor 100 ε;
        'plain' passes magrec's two numbers as a user would (tighter: small components count)."""
        if self.tolerances == "plain":
            return MAGREC_RTOL, MAGREC_ATOL
        w_norm = np.linalg.norm(omega_seed)
        atol = np.array([MAGREC_ATOL + MAGREC_RTOL * w_norm] * 3 + [MAGREC_ATOL + MAGREC_RTOL] * 4)
        return 100 * np.finfo(float).eps, atol

    def initial_quaternion(self, theta_rad):
        return quaternion_multiply(self.q_reference, quaternion_from_rotation_vector(theta_rad))

    def model_device_nT(self, x):
        """ĥ (N, 3) [nT, device frame, bias not included] and the states (N, 7)."""
        theta, omega_rad_s, p_seed = x[0:3], x[3:6], x[6:9]
        lam, mu, gamma, alpha, beta = x[9:14]
        y0 = np.concatenate([omega_rad_s / SEED_RATE_RAD_S, self.initial_quaternion(theta)])
        rtol, atol = self.integrator_tolerances(y0[:3])
        sol = solve_ivp(rotational_rhs_seed, (0.0, self.tau_seed[-1]), y0, method="DOP853",
                        t_eval=self.tau_seed, rtol=rtol, atol=atol, args=(lam, mu, p_seed, self.environment))
        if sol.status != 0:
            raise RuntimeError(sol.message)
        self.integrations += 1
        self.rhs_calls += sol.nfev
        states = sol.y.T
        h_body_nT = body_from_teme_many(states[:, 3:], self.h_teme_at_samples_nT)
        return h_body_nT @ device_matrix(gamma, alpha, beta).T, states

    def residuals_nT(self, x):
        """Residuals (measured − model) with each component's mean removed, flattened (3N,)."""
        r = self.h_device_nT - self.model_device_nT(x)[0]
        return (r - r.mean(axis=0)).ravel()

    def phi_nT2(self, x):
        r = self.residuals_nT(x)
        return float(r @ r)


# ---------------------------------------------------------------- the start (as bench_estimate.cpp)
def perturbed_start(truth, report_at_truth):
    """The truth moved by ±2 marginal σ per free parameter, signs alternating over θ1..3, ω1..3,
    p1..3, λ, μ, γ, α, β (bench/bench_estimate.cpp perturbed_start()), σ from magrec's fit started
    at the truth; θ as Q = Q_truth ∘ exp(δθ)."""
    order = report_at_truth["parameter_order"]
    sigma = dict(zip(order, np.sqrt(np.diag(np.array(report_at_truth["covariance"])))))
    shift = {name: (2.0 if c % 2 == 0 else -2.0) * sigma[name] for c, name in enumerate(PARAMETER_NAMES)}
    q_truth = np.array(truth["initial_state"]["quaternion"])
    q_truth /= np.linalg.norm(q_truth)
    dtheta = np.array([shift["theta1"], shift["theta2"], shift["theta3"]])
    start = {
        "parameters": {k: {"value": truth["parameters"][k]["value"] + shift[k]}
                       for k in ["lambda", "mu", "gamma", "alpha", "beta", "p1", "p2", "p3"]},
        "initial_state": {
            "t1": truth["initial_state"]["t1"],
            "omega_rad_s": [truth["initial_state"]["omega_rad_s"][i] + shift[f"omega{i + 1}"] for i in range(3)],
            "quaternion": list(quaternion_multiply(q_truth, quaternion_from_rotation_vector(dtheta))),
        },
        "note": "bench start of issue 18 item 5: the truth moved by +-2 marginal sigma, alternating "
                "(scripts/anchor-python-stack.py, as bench/bench_estimate.cpp perturbed_start)",
    }
    return start


def start_vector(start):
    """The start as the 14 parameters (θ = 0 about the start quaternion) and that quaternion."""
    par = start["parameters"]
    s = start["initial_state"]
    x0 = np.concatenate([np.zeros(3), s["omega_rad_s"], [par["p1"]["value"], par["p2"]["value"], par["p3"]["value"]],
                         [par[k]["value"] for k in ["lambda", "mu", "gamma", "alpha", "beta"]]])
    return x0, np.array(s["quaternion"])


# ---------------------------------------------------------------- magrec
def run_magrec_fit(magrec, initial_path, out_dir, max_iterations=None):
    cmd = [magrec, "fit", "--tle", f"{EXAMPLE_DIR}/satellite.tle", "--measurements",
           f"{EXAMPLE_DIR}/measurements.csv", "--initial", initial_path, "--calibration", "none", "--no-plot",
           "--out", out_dir]
    if max_iterations is not None:
        cmd += ["--max-iterations", str(max_iterations)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode not in (0, 4):
        sys.exit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return json.load(open(os.path.join(out_dir, "report.json")))


def magrec_vector(report, q_reference):
    """magrec's solution as the 14 parameters about q_reference (θ: the body rotation vector
    from q_reference to magrec's quaternion)."""
    par = report["parameters"]
    q = np.array(report["initial_state"]["quaternion"])
    q_ref_inv = q_reference * np.array([1, -1, -1, -1]) / np.linalg.norm(q_reference)
    theta = rotation_vector_from_quaternion(quaternion_multiply(q_ref_inv, q / np.linalg.norm(q)))
    return np.concatenate([theta, report["initial_state"]["omega_rad_s"],
                           [par["p1"]["value"], par["p2"]["value"], par["p3"]["value"]],
                           [par[k]["value"] for k in ["lambda", "mu", "gamma", "alpha", "beta"]]])


def magrec_model_device_nT(motion_csv):
    """magrec's model field ĥ + bias [nT, device frame] per sample, from its motion.csv (3 decimals)."""
    with open(motion_csv) as f:
        header = f.readline().strip().split(",")
        cols = [header.index(c) for c in ("h1_model", "h2_model", "h3_model")]
        return np.array([[float(line.split(",")[c]) for c in cols] for line in f if line.strip()])


def magrec_sigma(report):
    sigma = dict(zip(report["parameter_order"], np.sqrt(np.diag(np.array(report["covariance"])))))
    return np.array([sigma[name] for name in PARAMETER_NAMES])


def run_magrec_benchmark(bench, start_path, repetitions):
    """Google Benchmarks on the bundled example from the start file (bench/bench_estimate.cpp):
    BM_LocalFitBundledExampleAnchorStart (magrec::fit; /1 with the statistics at the solution, /0
    without) and BM_ModelBundledExampleAnchorStart (one model evaluation; /0 the state alone, /1
    with the Jacobian). Returns {(name, arg): [runs]}."""
    env = dict(os.environ, MAGREC_ANCHOR_START=os.path.abspath(start_path))
    cmd = [bench, "--benchmark_filter=BundledExampleAnchorStart", "--benchmark_format=json",
           f"--benchmark_repetitions={repetitions}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{proc.stderr}")
    out = {}
    for b in json.loads(proc.stdout)["benchmarks"]:
        if b.get("run_type") != "iteration" or b.get("error_occurred"):
            continue
        name, arg = b["run_name"].split("/")[:2]
        out.setdefault((name, arg), []).append(b)
    return out


def min_ms(runs, key):
    """The least time over the repetitions: the machine is shared, and waiting for a core only
    ever adds (docs/performance.md reports CPU time beside it)."""
    return float(min(b[key] for b in runs))


# ---------------------------------------------------------------- the Python fit
def python_fit(problem, x0, verbose):
    """least_squares, trust-region reflective, 2-point finite differences (scipy's step
    √ε max(1, |x_j|)), x_scale='jac'; stopping tolerances as magrec's Ceres options
    (function and parameter tolerance 1e-10)."""
    problem.integrations = problem.rhs_calls = 0
    wall0, cpu0 = time.perf_counter(), time.process_time()
    res = least_squares(problem.residuals_nT, x0, jac="2-point", method="trf", x_scale="jac",
                        ftol=1e-10, xtol=1e-10, gtol=1e-10, verbose=2 if verbose else 0)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    return res, wall, cpu, problem.integrations, problem.rhs_calls


def print_comparison(title, x_py, x_mg, sigma):
    print(f"\n{title}")
    print(f"  {'parameter':<8} {'Python':>20} {'magrec':>20} {'Python−magrec':>14} {'/σ':>10}")
    for i, name in enumerate(PARAMETER_NAMES):
        d = x_py[i] - x_mg[i]
        print(f"  {name:<8} {x_py[i]:20.12g} {x_mg[i]:20.12g} {d:14.3e} {d / sigma[i]:10.2e}  {PARAMETER_UNITS[i]}")


def main():
    ap = argparse.ArgumentParser(description=__doc__ or "anchor benchmark (see the first comment)")
    ap.add_argument("--out", default="/tmp/anchor-python-stack", help="working directory for the runs")
    ap.add_argument("--magrec", default="build/bin/magrec")
    ap.add_argument("--bench", default="build/bench/magrec_bench")
    ap.add_argument("--bench-repetitions", type=int, default=5)
    ap.add_argument("--python-fits", type=int, default=1, help="timed Python fits (each is minutes)")
    ap.add_argument("--tolerances", choices=["matched", "plain"], default="matched")
    ap.add_argument("--profile", action="store_true", help="cProfile one Python model evaluation")
    ap.add_argument("--verbose", action="store_true", help="least_squares' per-iteration lines")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    print("uptime before:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())

    # 1. magrec at the truth gives σ; the start is the truth moved by ±2σ (bench_estimate.cpp).
    truth = json.load(open(f"{EXAMPLE_DIR}/truth.json"))
    at_truth = run_magrec_fit(args.magrec, f"{EXAMPLE_DIR}/truth.json", os.path.join(args.out, "magrec-at-truth"))
    start = perturbed_start(truth, at_truth)
    start_path = os.path.join(args.out, "start.json")
    with open(start_path, "w") as f:
        json.dump(start, f, indent=1)
    print(f"start written to {start_path}")

    # 2. The Python problem.
    t_ns, h_device_nT = read_measurements(f"{EXAMPLE_DIR}/measurements.csv")
    times_s = (t_ns - t_ns[0]) / 1e9
    satrec = read_tle(f"{EXAMPLE_DIR}/satellite.tle")
    wall0 = time.perf_counter()
    environment = session_environment_spline(satrec, read_igrf_table(IGRF_FILE), t_ns[0], times_s[-1])
    environment_wall_s = time.perf_counter() - wall0
    x0, q_start = start_vector(start)
    problem = Problem(times_s, h_device_nT, environment, q_start, args.tolerances)
    wall0 = time.perf_counter()
    phi_start_py = problem.phi_nT2(x0)
    one_model_wall_s = time.perf_counter() - wall0
    print(f"Python: environment (SGP4 + IGRF at {environment.x.size} nodes, spline) {environment_wall_s:.2f} s; "
          f"one model evaluation {one_model_wall_s:.2f} s wall, {problem.rhs_calls} right-hand sides")
    py_model_runs = []
    for _ in range(3):
        wall0, cpu0 = time.perf_counter(), time.process_time()
        problem.model_device_nT(x0)
        py_model_runs.append((time.perf_counter() - wall0, time.process_time() - cpu0))
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        problem.phi_nT2(x0)
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(12)

    # 3. Same problem at the start?
    mg_start = run_magrec_fit(args.magrec, start_path, os.path.join(args.out, "magrec-start"), max_iterations=0)
    mg_fit = run_magrec_fit(args.magrec, start_path, os.path.join(args.out, "magrec-fit"))
    sigma = magrec_sigma(mg_fit)
    print(f"\nΦ at the start: Python {phi_start_py:.10e} nT², magrec {mg_start['phi_nT2']:.10e} nT², "
          f"relative difference {(phi_start_py - mg_start['phi_nT2']) / mg_start['phi_nT2']:.2e}")
    print_comparison("start parameters (magrec: its report at --max-iterations 0)", x0,
                     magrec_vector(mg_start, q_start), sigma)

    # 4. magrec timed first (again after the Python fits: the least of both is kept), then the
    #    Python fit.
    print("\nuptime before magrec's benchmark:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    bench = run_magrec_benchmark(args.bench, start_path, args.bench_repetitions)
    fits = []
    for k in range(args.python_fits):
        res, wall, cpu, integrations, rhs_calls = python_fit(problem, x0, args.verbose)
        fits.append((wall, cpu))
        print(f"Python fit {k + 1}: {wall:.1f} s wall, {cpu:.1f} s CPU, status {res.status} ({res.message}), "
              f"nfev {res.nfev}, njev {res.njev}, integrations {integrations}, right-hand sides {rhs_calls}")
    x_py = res.x
    phi_py = 2.0 * res.cost
    x_mg = magrec_vector(mg_fit, q_start)
    print(f"\nΦ at the solution: Python {phi_py:.10e} nT², magrec {mg_fit['phi_nT2']:.10e} nT², "
          f"difference {phi_py - mg_fit['phi_nT2']:.3e} nT² (relative {(phi_py - mg_fit['phi_nT2']) / mg_fit['phi_nT2']:.2e})")
    phi_py_at_mg = problem.phi_nT2(x_mg)
    print(f"Python's Φ at magrec's solution {phi_py_at_mg:.10e} nT² (Python's own minimum − this: "
          f"{phi_py - phi_py_at_mg:.3e} nT²)")
    print_comparison("solution (θ about the start quaternion; /σ: magrec's formal σ)", x_py, x_mg, sigma)
    d = problem.model_device_nT(x_mg)[0] + np.array(mg_fit["bias_nT"]) - magrec_model_device_nT(
        os.path.join(args.out, "magrec-fit", "motion.csv"))
    print(f"the model at magrec's solution, Python − magrec's motion.csv (ĥ + bias, 3N values): "
          f"max {np.abs(d).max():.2e} nT, RMS {np.sqrt(np.mean(d * d)):.2e} nT")
    r = h_device_nT - problem.model_device_nT(x_py)[0]
    print("bias (eliminated; the mean residual at the solution): Python", np.round(r.mean(axis=0), 3),
          "nT, magrec", mg_fit["bias_nT"], "nT")

    # 5. magrec timed by its Google Benchmark, same start file.
    for key, runs in run_magrec_benchmark(args.bench, start_path, args.bench_repetitions).items():
        bench.setdefault(key, []).extend(runs)
    print("\nuptime after:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    py_wall, py_cpu = min(f[0] for f in fits), min(f[1] for f in fits)
    py_trials, py_accepted = res.nfev - 1, res.njev - 1  # trial steps (as Ceres' iterations), accepted
    rows = [("Python (SciPy trf, 2-point FD)", py_wall * 1e3, py_cpu * 1e3, py_trials,
             f"{py_accepted} accepted; {res.nfev} f + {res.njev} J = {integrations} integrations")]
    for arg, label in (("1", "magrec::fit (with statistics)"), ("0", "magrec::fit (no statistics)")):
        runs = bench.get(("BM_LocalFitBundledExampleAnchorStart", arg), [])
        if runs:
            iters = int(runs[0]["solver_iterations"])
            rows.append((label, min_ms(runs, "real_time"), min_ms(runs, "cpu_time"), iters,
                         f"{iters} solver iterations, each one integration with sensitivities (most of them at the coarse phase's looser tolerance)"))
    print(f"\nper fit ({len(fits)} Python fit(s), min; magrec: least of 2 × {args.bench_repetitions} repetitions)")
    print(f"{'':34} {'wall/fit':>12} {'CPU/fit':>12} {'iterations':>10} {'wall/iter':>12} {'CPU/iter':>12}")
    for label, wall_ms, cpu_ms, iters, evals in rows:
        print(f"{label:34} {wall_ms:10.1f}ms {cpu_ms:10.1f}ms {iters:10d} {wall_ms / iters:10.2f}ms "
              f"{cpu_ms / iters:10.2f}ms  {evals}")
    for label, wall_ms, cpu_ms, iters, _ in rows[1:]:
        print(f"ratio Python / {label}: per fit {rows[0][1] / wall_ms:.0f} (wall), {rows[0][2] / cpu_ms:.0f} (CPU); "
              f"per iteration {(rows[0][1] / rows[0][3]) / (wall_ms / iters):.0f} (wall), "
              f"{(rows[0][2] / rows[0][3]) / (cpu_ms / iters):.0f} (CPU)")
    py_one_wall_ms = 1e3 * min(r[0] for r in py_model_runs)
    py_one_cpu_ms = 1e3 * min(r[1] for r in py_model_runs)
    print(f"\none model evaluation at the start (Python: least of 3; magrec: least of 2 × {args.bench_repetitions})")
    print(f"  Python, state only (solve_ivp DOP853, {problem.rhs_calls // problem.integrations} right-hand sides): "
          f"{py_one_wall_ms:.0f} ms wall, {py_one_cpu_ms:.0f} ms CPU; "
          f"{1e3 * py_one_cpu_ms / (problem.rhs_calls / problem.integrations):.1f} µs CPU per right-hand side")
    for arg, label in (("0", "state only"), ("1", "with the 3N × 15 Jacobian")):
        runs = bench.get(("BM_ModelBundledExampleAnchorStart", arg), [])
        if runs:
            w, c = min_ms(runs, "real_time"), min_ms(runs, "cpu_time")
            print(f"  magrec, {label}: {w:.2f} ms wall, {c:.2f} ms CPU; Python state only / this: "
                  f"{py_one_wall_ms / w:.0f} (wall), {py_one_cpu_ms / c:.0f} (CPU)")
    print(f"  Python's Jacobian: 14 state-only integrations, {14 * py_one_cpu_ms:.0f} ms CPU")
    print(f"peak RSS of this script: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
