#!/usr/bin/env python3
"""A numba peer of ascentmc's closed loop: the same work written as a competent Python engineer
would, to measure ascentmc's CPU throughput against (benches/peer/bench_vs_peer.sh).

The model is transcribed here from docs/model.md on its own (7 states, the Appendix A
atmosphere and aerodynamics with C_L per degree, back-pressure thrust, staging by mass); the
law is ascentmc's gain schedule read from `ascentmc reference --out DIR` (DIR/schedule.parquet:
the reference and its 13 gains per mass node, interpolated linearly in mass at every
right-hand-side call, the gimbal clamped at 10 deg); RK4 at a fixed step (0.2 s by default)
with a step landing on staging, the end where a = a_f by secant on the last step. The runs are
`ascentmc bench`'s built-in set (+-1% in V0 and gamma0, +-5% in C_D and Iyy). Runs go in
parallel over the cores (numba prange), one scalar time loop per run.

Usage: peer.py SCHEDULE.parquet RUNS [--dt 0.2] [--reps 2]; prints one JSON line with the
best wall time of the repetitions, trajectories per second and the runs' mean final mass.
"""
import argparse
import json
import math
import time

import numpy as np
import pyarrow.parquet as pq
from numba import njit, prange

# docs/model.md: constants (paper 2.1, Appendix A, the reconstructions R1-R10).
RE = 6_377_940.0
G0 = 9.807
MU = G0 * RE * RE
TVAC = 2_585_880.0
C_EX = 4217.0
AE = 3.751467368
IYY_A, IYY_B = 5.47844e8, 2.62200e6
M0 = 1_569_340.69
M_STAGE = 936_518.0
M_DROP = 98_582.0
S_REF, CBAR = 131.306369, 84.205877
ARM = 34.2
R0, V0, GAMMA0 = 6_378_833.0, 118.63, math.radians(78.0)
HP, HA = 148_164.0, 277_813.0
A_F = RE + 0.5 * (HP + HA)
SOUND_A0 = 332.9494352
SOUND_C = np.array([1.02207711387, -2.62500934305e-2, 1.42474099963e-3, -2.98404907679e-5,
                    2.74897035390e-7, -1.09152741878e-9, 1.47617851753e-12])
RHO_A = np.array([-3.48643241e-2, 3.50991865e-3, -8.33000535e-5, 1.15219733e-6])
RHO_B = np.array([1.02280550, 0.12122693, 1.225])
CD0 = np.array([0.160, 0.215, 0.129, 10.0, 0.850, 0.814, -0.800, 0.750])
CM1 = np.array([-0.27101094838599e-3, 0.11682570862606e-1, 0.16851032948609e-2,
                0.35751730216124e-2])
E1, E2, MACH0, M1C, M2C, WN = (0.31816920579938e-2, 0.35019268019610e-1, 1.3713067220255, 1.5,
                               1.0e6, 0.84593773937827)
GIMBAL = math.radians(10.0)


@njit(inline="always", error_model="numpy")
def sched_row(tab, first, n, m):
    """The schedule's interval at mass m in the stage whose n rows start at `first` (uniform
    grid in mass): the row index and the weight of the next row."""
    m0 = tab[first, 0]
    u = (m0 - m) / (m0 - tab[first + n - 1, 0]) * (n - 1)
    i = 0 if u != u else min(max(int(math.floor(u)), 0), n - 2)
    a = first + i
    return a, (m - tab[a, 0]) / (tab[a + 1, 0] - tab[a, 0])


@njit(inline="always", error_model="numpy")
def rhs(x, stage, tab, first, n, tau_p, cd_s, iyy_s, d):
    r, v, gamma, m, theta, q = x[0], x[2], x[3], x[4], x[5], x[6]
    j, w = sched_row(tab, first, n, m)
    t0, t1 = tab[j], tab[j + 1]

    def sv(c):
        return t0[c + 1] + w * (t1[c + 1] - t0[c + 1])

    dr, dv, dg = r - sv(0), v - sv(1), gamma - sv(2)
    theta_cmd = sv(3) + sv(10) * dr + sv(11) * dv + sv(12) * dg
    beta = sv(4) + sv(7) * dr + sv(8) * dv + sv(9) * dg + sv(5) * (theta - theta_cmd) \
        + sv(6) * tau_p * q
    beta = min(max(beta, -GIMBAL), GIMBAL)
    h = (r - RE) * 1e-3
    hs = min(h, 160.0)
    a = SOUND_C[6]
    for i in range(5, -1, -1):
        a = a * hs + SOUND_C[i]
    a *= SOUND_A0
    poly = h * (RHO_A[0] + h * (RHO_A[1] + h * (RHO_A[2] + h * RHO_A[3])))
    rho = RHO_B[2] * math.exp(-RHO_B[0] - RHO_B[1] * h + RHO_B[0] * math.exp(-poly))
    p = rho * a * a / 1.4
    mach = v / a
    qbar = 0.5 * rho * v * v
    alpha = theta - gamma
    ad = math.degrees(alpha)
    cl = (0.043 + 1.625e-3 * mach) * ad
    cd0 = CD0[0] + (CD0[1] + CD0[2] * math.atan(CD0[3] * (mach - CD0[4]))) \
        * (1.0 + CD0[5] * math.exp(CD0[6] * (mach - CD0[7]) * (mach - CD0[7])))
    cd = (cd0 + (-3.125e-5 * mach + 1.3e-3) * ad * ad) * (1.0 if stage == 1 else 0.5) * cd_s
    dm = mach - MACH0
    cm = CM1[0] * mach * ad + CM1[1] * ad + CM1[2] * mach + CM1[3] \
        + (E1 * ad + E2) * math.exp(-dm * dm * (M1C - 2.0 / math.pi * math.atan(M2C * dm)) / WN)
    engines = 10.0 if stage == 1 else 3.0
    thrust = engines * (TVAC - p * AE)
    g = G0 * (RE / r) * (RE / r)
    sg, cgm = math.sin(gamma), math.cos(gamma)
    d[0] = v * sg
    d[1] = v * cgm / r
    d[2] = (thrust * math.cos(alpha + beta) - qbar * S_REF * cd) / m - g * sg
    d[3] = (thrust * math.sin(alpha + beta) + qbar * S_REF * cl) / (m * v) + (v / r - g / v) * cgm
    d[4] = -engines * TVAC / C_EX
    d[5] = q + d[1]
    iyy = (IYY_A * m / M0 + IYY_B) * iyy_s
    d[6] = (qbar * S_REF * CBAR * cm - thrust * ARM * math.sin(beta)) / iyy


@njit(inline="always", error_model="numpy")
def rk4(x, h, stage, tab, first, n, tau_p, cd_s, iyy_s, out, k1, k2, k3, k4, y):
    rhs(x, stage, tab, first, n, tau_p, cd_s, iyy_s, k1)
    for i in range(7):
        y[i] = x[i] + 0.5 * h * k1[i]
    rhs(y, stage, tab, first, n, tau_p, cd_s, iyy_s, k2)
    for i in range(7):
        y[i] = x[i] + 0.5 * h * k2[i]
    rhs(y, stage, tab, first, n, tau_p, cd_s, iyy_s, k3)
    for i in range(7):
        y[i] = x[i] + h * k3[i]
    rhs(y, stage, tab, first, n, tau_p, cd_s, iyy_s, k4)
    for i in range(7):
        out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


@njit(inline="always", error_model="numpy")
def sma(r, v):
    return 1.0 / (2.0 / r - v * v / MU)


@njit(parallel=True, error_model="numpy", cache=True)
def fly_all(x0s, cd_s, iyy_s, tab, f1, n1, f2, n2, tau_p, dt, mf_out, steps_out):
    for k in prange(x0s.shape[0]):
        x = x0s[k].copy()
        xn = np.empty(7)
        k1, k2, k3, k4, y = np.empty(7), np.empty(7), np.empty(7), np.empty(7), np.empty(7)
        t = 0.0
        t_stage = (x[4] - M_STAGE) / (10.0 * TVAC / C_EX)
        stage, first, n = 1, f1, n1
        steps = 0
        while t < 700.0:
            h = dt
            landing = stage == 1 and t + h >= t_stage - 1e-12
            if landing:
                h = t_stage - t
            rk4(x, h, stage, tab, first, n, tau_p, cd_s[k], iyy_s[k], xn, k1, k2, k3, k4, y)
            steps += 1
            if stage == 2 and sma(xn[0], xn[2]) >= A_F:
                # Secant on the step length for a(h*) = a_f.
                h0, f0 = 0.0, sma(x[0], x[2]) - A_F
                h1, f1s = h, sma(xn[0], xn[2]) - A_F
                for _ in range(30):
                    hm = h1 - f1s * (h1 - h0) / (f1s - f0) if f1s != f0 else 0.5 * (h0 + h1)
                    hm = min(max(hm, 0.0), h)
                    rk4(x, hm, stage, tab, first, n, tau_p, cd_s[k], iyy_s[k], xn, k1, k2, k3,
                        k4, y)
                    fm = sma(xn[0], xn[2]) - A_F
                    h0, f0, h1, f1s = h1, f1s, hm, fm
                    if abs(h1 - h0) < 1e-6 or abs(fm) < 1e-6:
                        break
                x[:] = xn
                break
            x[:] = xn
            t += h
            if landing:
                x[4] -= M_DROP
                stage, first, n = 2, f2, n2
        mf_out[k] = x[4]
        steps_out[k] = steps


def bench_runs(n):
    """ascentmc bench's built-in runs: a low-discrepancy walk over +-1% in V0 and gamma0, +-5%
    in C_D and Iyy (the initial pitch at gamma0, the pitch rate making theta-dot zero)."""
    mult = [0.6180339887, 0.4142135624, 0.7320508076, 0.2360679775]
    i = np.arange(n, dtype=np.float64) + 0.5
    u = [((i * c) % 1.0) * 2.0 - 1.0 for c in mult]
    v0 = V0 * (1.0 + 0.01 * u[0])
    g0 = GAMMA0 * (1.0 + 0.01 * u[1])
    x0 = np.zeros((n, 7))
    x0[:, 0], x0[:, 2], x0[:, 3], x0[:, 4], x0[:, 5] = R0, v0, g0, M0, g0
    x0[:, 6] = -v0 * np.cos(g0) / R0
    return x0, 1.0 + 0.05 * u[2], 1.0 + 0.05 * u[3]


def load_schedule(path):
    t = pq.read_table(path)
    meta = pq.ParquetFile(path).metadata.metadata
    cols = ["mass_kg", "r_m", "v_mps", "gamma_rad", "theta_rad", "beta_rad", "k_btheta", "k_bq",
            "k_br", "k_bv", "k_bgamma", "k_thetar", "k_thetav", "k_thetagamma", "q_ref_radps"]
    stage = np.asarray(t.column("stage"))
    tab = np.stack([np.asarray(t.column(c), dtype=np.float64) for c in cols], axis=1)
    f1, n1 = int(np.argmax(stage == 1)), int((stage == 1).sum())
    f2, n2 = int(np.argmax(stage == 2)), int((stage == 2).sum())
    tau_p = float(meta[b"tau_p_s"])
    return np.ascontiguousarray(tab), f1, n1, f2, n2, tau_p


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("schedule")
    ap.add_argument("runs", type=int)
    ap.add_argument("--dt", type=float, default=0.2)
    ap.add_argument("--reps", type=int, default=2)
    a = ap.parse_args()
    tab, f1, n1, f2, n2, tau_p = load_schedule(a.schedule)
    x0, cd_s, iyy_s = bench_runs(a.runs)
    mf, steps = np.empty(a.runs), np.empty(a.runs, dtype=np.int64)
    t0 = time.perf_counter()
    fly_all(x0[:8], cd_s[:8], iyy_s[:8], tab, f1, n1, f2, n2, tau_p, a.dt, mf[:8], steps[:8])
    compile_s = time.perf_counter() - t0
    best = math.inf
    for _ in range(a.reps):
        t0 = time.perf_counter()
        fly_all(x0, cd_s, iyy_s, tab, f1, n1, f2, n2, tau_p, a.dt, mf, steps)
        best = min(best, time.perf_counter() - t0)
    print(json.dumps({"runs": a.runs, "dt_s": a.dt, "best_seconds": best,
                      "trajectories_per_second": a.runs / best, "compile_seconds": compile_s,
                      "mean_m_f_kg": float(mf.mean()), "mean_steps": float(steps.mean())}))


if __name__ == "__main__":
    main()
