/* The map `ppsmc bench` times, written by hand in C: the paper's second-order
 * scenario (oscillator wn = 2, zeta = 0.15, e(0) = [2, -0.3], PPF (2.5, 0.35, 1.4),
 * hybrid gain k0 = 0.8, k1 = 1.6, gamma = 0.7, eps0 = 0.3, eps = 0.01, Gaussian
 * Lambda = 0.9, c = 0.8, smoothed sign delta = 0.01, u_max = 6.097,
 * d = 0.25 sin(10 t), T = 10 s, dt = 1e-3, forward Euler with the command held), with
 * the online metrics (J_u, J_peak, J_viol, IAE, ISE, peak_u, chattering, saturated
 * fraction, reaching time), for the laws non_ppf, ppf_as_written and ppf_barrier.
 *
 * The arithmetic is ppsmc's, operation for operation (the same recurrences: rho by its
 * decay factor re-anchored every 64 steps, the sine by rotation re-anchored every 64
 * steps, the kernels of ppsmc-core for xi (statrs' rational approximations in Estrin's
 * form) and chi's exponential, the Gaussian gain's polynomial in Estrin's form, the
 * plant's Euler step (e2 + dt (f + d)) + (dt g) u, glibc's pow, log and exp where ppsmc
 * calls them), so the metrics can be compared with ppsmc's to the last digits. What is
 * left out is only what ppsmc carries for generality: the Result plumbing, the
 * finiteness checks, the row of diagnostics, the dispatch over plants, signals and laws.
 *
 *   scalar: one run at a time.
 *   batch:  8 runs stepped together as arrays (structure of arrays, one loop over the
 *           lanes per stage, branch-free selects where the stage has no call, so the
 *           compiler vectorises it); all lanes start from e(0), so each lane does the
 *           work of one paper run and every lane must give the scalar run's metrics.
 *
 * Usage: paper_loop scalar|batch LAW RUNS   (RUNS: at most this many runs per timed
 *        repeat; prints one JSON object)
 * Build: cc -O3 -ffp-contract=off paper_loop.c -lm   (bench/compare/run_c.sh)
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "erfinv_coeffs.h"

#define WN 2.0
#define ZETA 0.15
#define RHO0 2.5
#define RHO_INF 0.35
#define LAMBDA 1.4
#define K0 0.8
#define K1 1.6
#define GAMMA 0.7
#define EPS0 0.3
#define EPS 0.01
#define GLAMBDA 0.9
#define C_SLOPE 0.8
#define DELTA 0.01
#define U_MAX 6.097
#define D_AMP 0.25
#define D_OMEGA 10.0
#define DT 1e-3
#define NSTEPS 10000
#define ANCHOR 64
#define LANES 8

enum law { NON_PPF, AS_WRITTEN, BARRIER };

/* ppsmc-core's kernels::estrin: the polynomial c[0] + c[1] z + ... in Estrin's form,
 * written out for the sizes used (n is a constant after inlining). */
static inline double poly(double z, const double *c, int n) {
    double z2 = z * z, z4 = z2 * z2;
    double lo = ((c[0] + c[1] * z) + z2 * (c[2] + c[3] * z));
    if (n == 7) return lo + z4 * ((c[4] + c[5] * z) + z2 * c[6]);
    double l8 = lo + z4 * ((c[4] + c[5] * z) + z2 * (c[6] + c[7] * z));
    switch (n) {
    case 8: return l8;
    case 9: return l8 + (z4 * z4) * c[8];
    case 10: return l8 + (z4 * z4) * (c[8] + c[9] * z);
    case 11: return l8 + (z4 * z4) * ((c[8] + c[9] * z) + z2 * c[10]);
    case 12: return l8 + (z4 * z4) * ((c[8] + c[9] * z) + z2 * (c[10] + c[11] * z));
    default: abort();
    }
}
#define POLY(z, name) poly((z), ERF_INV_##name, (int)(sizeof ERF_INV_##name / sizeof(double)))

/* statrs' erf_inv_impl(p, q, s). */
static double erf_inv_impl(double p, double q, double s) {
    double r;
    if (p <= 0.5) {
        double y = 0.0891314744949340820313, g = p * (p + 10.0);
        r = POLY(p, AN) / POLY(p, AD);
        return s * (g * y + g * r);
    } else if (q >= 0.25) {
        double y = 2.249481201171875, g = sqrt(-2.0 * log(q)), xs = q - 0.25;
        r = POLY(xs, BN) / POLY(xs, BD);
        return s * (g / (y + r));
    }
    double x = sqrt(-log(q)), y, xs;
    if (x < 3.0) {
        y = 0.807220458984375; xs = x - 1.125; r = POLY(xs, CN) / POLY(xs, CD);
    } else if (x < 6.0) {
        y = 0.93995571136474609375; xs = x - 3.0; r = POLY(xs, DN) / POLY(xs, DD);
    } else if (x < 18.0) {
        y = 0.98362827301025390625; xs = x - 6.0; r = POLY(xs, EN) / POLY(xs, ED);
    } else if (x < 44.0) {
        y = 0.99714565277099609375; xs = x - 18.0; r = POLY(xs, FN) / POLY(xs, FD);
    } else {
        y = 0.99941349029541015625; xs = x - 44.0; r = POLY(xs, GN) / POLY(xs, GD);
    }
    return s * (y * x + r * x);
}
/* xi = erfinv(x / rho), the margin form for |x| >= rho / 2 (ppsmc_core::transform's
 * f64 path: one kernel, p = |x| / rho or p = 1 - m with m = (rho - |x|) / rho). */
static inline double xi_from_x(double x, double rho) {
    double ax = fabs(x), gap = rho - ax, p, q;
    if (!(ax < rho / 2.0)) { q = gap / rho; p = 1.0 - q; }
    else { p = ax / rho; q = 1.0 - p; }
    double mag = erf_inv_impl(p, q, 1.0);
    return x < 0.0 ? -mag : mag;
}

/* ppsmc-core's kernels::exp: n = round(x / ln 2) by the 1.5 2^52 shift, e^r =
 * 1 + (r + r^2 Q(r)) (degree-13 Taylor in Estrin's form), times 2^n from its bits. */
static const double EXP_Q[12] = {0.5, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0, 1.0 / 720.0,
    1.0 / 5040.0, 1.0 / 40320.0, 1.0 / 362880.0, 1.0 / 3628800.0, 1.0 / 39916800.0,
    1.0 / 479001600.0, 1.0 / 6227020800.0};
static inline double exp_k(double x) {
    const double SHIFT = 6755399441055744.0;
    if (!(fabs(x) < 708.0)) return exp(x);
    double kf = x * M_LOG2E + SHIFT, n = kf - SHIFT;
    double r = (x - n * 6.93147180369123816490e-01) - n * 1.90821492927058770002e-10;
    double pr = 1.0 + (r + (r * r) * poly(r, EXP_Q, 12));
    int64_t kb, sb;
    memcpy(&kb, &kf, 8); memcpy(&sb, &SHIFT, 8);
    uint64_t e = (uint64_t)(kb - sb + 1023) << 52;
    double two_n;
    memcpy(&two_n, &e, 8);
    return pr * two_n;
}

/* The parts every law shares, computed once per run as ppsmc builds them. */
struct consts {
    double eps0g, gscale, q, sd, cd, fa, fb, sqrt_pi_2, gp[5];
};
static struct consts make_consts(void) {
    struct consts k;
    k.eps0g = pow(EPS0, GAMMA);
    k.gscale = GLAMBDA * sqrt(M_PI / 2.0);
    k.q = exp(-LAMBDA * DT);
    k.sd = sin(D_OMEGA * DT);
    k.cd = cos(D_OMEGA * DT);
    k.fa = -2.0 * ZETA * WN;
    k.fb = WN * WN;
    k.sqrt_pi_2 = sqrt(M_PI) / 2.0;
    k.gp[0] = k.gscale; k.gp[1] = k.gscale / 2.0; k.gp[2] = k.gscale / 8.0;
    k.gp[3] = k.gscale / 48.0; k.gp[4] = k.gscale / 384.0;
    return k;
}

/* G_hyb(s) (ppsmc_core::gain): outer law with pow, Gaussian inner law by its Taylor
 * polynomial in z = s^2 below 2^-9 (always, for |s| <= eps = 0.01), in Estrin's form
 * with the scale folded into the coefficients. */
static inline double gain(const struct consts *k, double s) {
    double r = fabs(s);
    if (r > EPS) {
        double rg = pow(r, GAMMA);
        return K0 + K1 * rg / (k->eps0g + rg);
    }
    double z = r * r;
    if (z < 1.0 / 512.0) {
        double c0 = k->gscale, c1 = k->gscale / 2.0, c2 = k->gscale / 8.0,
               c3 = k->gscale / 48.0, c4 = k->gscale / 384.0, z2 = z * z;
        return (c0 - c1 * z) + z2 * ((c2 - c3 * z) + c4 * z2);
    }
    return k->gscale * exp(-(z / 2.0));
}

/* d(t_kk) = 0.25 sin(10 t_kk) on the grid (ppsmc_sim::disturbance::SineGrid): (sin,
 * cos) advanced by the rotation through omega dt, recomputed exactly every 64 steps. */
static inline double next_d(const struct consts *k, long kk, double *s_sin, double *c_sin) {
    if (kk % ANCHOR == 0) {
        double th = D_OMEGA * ((double)kk * DT);
        *s_sin = sin(th); *c_sin = cos(th);
    } else {
        double s0 = *s_sin, c0 = *c_sin;
        *s_sin = s0 * k->cd + c0 * k->sd;
        *c_sin = c0 * k->cd - s0 * k->sd;
    }
    return D_AMP * *s_sin;
}

struct metrics {
    double j_u, j_peak, j_viol, iae, ise, peak_u, tv, reach, duration;
    long n, n_sat;
};

/* ---------------------------------------------------------------- scalar */
static struct metrics run_scalar(enum law law, const struct consts *k) {
    struct metrics m = {0};
    m.reach = NAN;
    double e1 = 2.0, e2 = -0.3;
    double w = 0.0, s_sin = 0.0, c_sin = 1.0;
    double pt = 0, pa = 0, psq = 0, pu = 0, pv = 0;
    double d = 0.0;
    /* d(t_0) */
    s_sin = sin(0.0); c_sin = cos(0.0); d = D_AMP * s_sin;
    for (long j = 0; j <= NSTEPS; j++) {
        double t = (double)j * DT;
        /* rho by the memo: exact at t_0 and every 64 steps from t_1, else w q. */
        if (j == 0 || (j - 1) % ANCHOR == 0) w = (RHO0 - RHO_INF) * exp(-LAMBDA * t);
        else w = w * k->q;
        double rho = w + RHO_INF, rho_dot = -LAMBDA * w;
        double f = k->fa * e2 - k->fb * e1;
        double s, num, g;
        if (law == NON_PPF) {
            s = e2 + C_SLOPE * e1;
            g = gain(k, s);
            num = -f - C_SLOPE * e2 - g * (s / (fabs(s) + DELTA));
        } else if (law == AS_WRITTEN) {
            double psi = e1 / rho;
            s = e2 + C_SLOPE * psi;
            g = gain(k, s);
            num = -f - (C_SLOPE / rho) * (e2 - rho_dot * psi) - g * (s / (fabs(s) + DELTA));
        } else {
            double xi = xi_from_x(e1, rho), psi = e1 / rho;
            s = e2 + C_SLOPE * xi;
            g = gain(k, s);
            double c_chi = (C_SLOPE * k->sqrt_pi_2 / rho) * exp_k(xi * xi);
            num = -f - c_chi * (e2 - rho_dot * psi) - g * (s / (fabs(s) + DELTA));
        }
        int sat = fabs(num) > U_MAX;
        double u = sat ? copysign(U_MAX, num) : num;
        /* metrics (ppsmc_sim::metrics::MetricsAcc) */
        double a = fabs(e1);
        if (a >= m.j_peak * rho) m.j_peak = fmax(m.j_peak, a / rho);
        if (fabs(u) > m.peak_u) m.peak_u = fabs(u);
        if (isnan(m.reach) && fabs(s) <= EPS) m.reach = t;
        m.n++;
        m.n_sat += sat;
        double sq = e1 * e1, v = a - rho;
        if (j > 0) {
            double h = 0.5 * (t - pt);
            m.j_u += h * (pu * pu + u * u);
            m.iae += h * (pa + a);
            m.ise += h * (psq + sq);
            m.tv += fabs(u - pu);
            if (v > 0.0 || pv > 0.0) m.j_viol += h * (fmax(pv, 0.0) + fmax(v, 0.0));
        }
        pt = t; pa = a; psq = sq; pu = u; pv = v;
        if (j == NSTEPS) break;
        /* Euler with u held, u last (ppsmc_sim::plant::Plant::euler_of); then d(t_{j+1})
         * by rotation, exact every 64 steps. */
        double e1n = e1 + DT * e2;
        e2 = (e2 + DT * (f + d)) + (DT * 1.0) * u;
        e1 = e1n;
        d = next_d(k, j + 1, &s_sin, &c_sin);
    }
    m.duration = pt;
    return m;
}

/* ---------------------------------------------------------------- batch */
static void run_batch(enum law law, const struct consts *k, struct metrics out[LANES]) {
    double e1[LANES], e2[LANES], s[LANES], g[LANES], xi[LANES], u[LANES];
    double j_u[LANES], j_peak[LANES], j_viol[LANES], iae[LANES], ise[LANES], peak_u[LANES];
    double tv[LANES], reach[LANES], pa[LANES], psq[LANES], pu[LANES], pv[LANES];
    long n_sat[LANES];
    for (int i = 0; i < LANES; i++) {
        e1[i] = 2.0; e2[i] = -0.3;
        j_u[i] = j_peak[i] = j_viol[i] = iae[i] = ise[i] = peak_u[i] = tv[i] = 0.0;
        pa[i] = psq[i] = pu[i] = pv[i] = 0.0;
        reach[i] = NAN; n_sat[i] = 0; xi[i] = 0.0;
    }
    double w = 0.0, s_sin = sin(0.0), c_sin = cos(0.0), d = D_AMP * s_sin, pt = 0.0;
    for (long j = 0; j <= NSTEPS; j++) {
        double t = (double)j * DT;
        if (j == 0 || (j - 1) % ANCHOR == 0) w = (RHO0 - RHO_INF) * exp(-LAMBDA * t);
        else w = w * k->q;
        double rho = w + RHO_INF, rho_dot = -LAMBDA * w, c_rho = C_SLOPE / rho;
        if (law == BARRIER)
            for (int i = 0; i < LANES; i++) xi[i] = xi_from_x(e1[i], rho);
        for (int i = 0; i < LANES; i++)
            s[i] = law == NON_PPF ? e2[i] + C_SLOPE * e1[i]
                 : law == AS_WRITTEN ? e2[i] + C_SLOPE * (e1[i] / rho)
                 : e2[i] + C_SLOPE * xi[i];
        /* The inner law's polynomial for every lane (vectorised), then the lanes
         * outside the tube (or past the polynomial's range) get the exact branch. */
        for (int i = 0; i < LANES; i++) {
            double z = s[i] * s[i], z2 = z * z;
            g[i] = (k->gp[0] - k->gp[1] * z) + z2 * ((k->gp[2] - k->gp[3] * z) + k->gp[4] * z2);
        }
        for (int i = 0; i < LANES; i++)
            if (fabs(s[i]) > EPS || !(s[i] * s[i] < 1.0 / 512.0)) g[i] = gain(k, s[i]);
        if (law == BARRIER)
            for (int i = 0; i < LANES; i++) xi[i] = (C_SLOPE * k->sqrt_pi_2 / rho) * exp_k(xi[i] * xi[i]);
        for (int i = 0; i < LANES; i++) {
            double f = k->fa * e2[i] - k->fb * e1[i], psi = e1[i] / rho;
            double sw = g[i] * (s[i] / (fabs(s[i]) + DELTA));
            double n = law == NON_PPF ? -f - C_SLOPE * e2[i] - sw
                     : law == AS_WRITTEN ? -f - c_rho * (e2[i] - rho_dot * psi) - sw
                     : -f - xi[i] * (e2[i] - rho_dot * psi) - sw;
            int sat = fabs(n) > U_MAX;
            u[i] = sat ? copysign(U_MAX, n) : n;
            n_sat[i] += sat;
        }
        for (int i = 0; i < LANES; i++) {
            double a = fabs(e1[i]), sq = e1[i] * e1[i], v = a - rho, ui = u[i];
            j_peak[i] = fmax(j_peak[i], a / rho);
            peak_u[i] = fmax(peak_u[i], fabs(ui));
            if (j > 0) {
                double h = 0.5 * (t - pt);
                j_u[i] += h * (pu[i] * pu[i] + ui * ui);
                iae[i] += h * (pa[i] + a);
                ise[i] += h * (psq[i] + sq);
                tv[i] += fabs(ui - pu[i]);
                j_viol[i] += h * (fmax(pv[i], 0.0) + fmax(v, 0.0));
            }
            pa[i] = a; psq[i] = sq; pu[i] = ui; pv[i] = v;
        }
        for (int i = 0; i < LANES; i++)
            if (isnan(reach[i]) && fabs(s[i]) <= EPS) reach[i] = t;
        pt = t;
        if (j == NSTEPS) break;
        for (int i = 0; i < LANES; i++) {
            double f = k->fa * e2[i] - k->fb * e1[i];
            double e1n = e1[i] + DT * e2[i];
            e2[i] = (e2[i] + DT * (f + d)) + (DT * 1.0) * u[i];
            e1[i] = e1n;
        }
        d = next_d(k, j + 1, &s_sin, &c_sin);
    }
    for (int i = 0; i < LANES; i++) {
        out[i] = (struct metrics){j_u[i], j_peak[i], j_viol[i], iae[i], ise[i], peak_u[i],
                                  tv[i], reach[i], pt, NSTEPS + 1, n_sat[i]};
    }
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: %s scalar|batch non_ppf|ppf_as_written|ppf_barrier RUNS [fixed]\n",
                argv[0]);
        return 2;
    }
    int batch = strcmp(argv[1], "batch") == 0;
    enum law law = strcmp(argv[2], "non_ppf") == 0 ? NON_PPF
                 : strcmp(argv[2], "ppf_as_written") == 0 ? AS_WRITTEN
                 : strcmp(argv[2], "ppf_barrier") == 0 ? BARRIER : (enum law)-1;
    if ((int)law < 0) { fprintf(stderr, "unknown law %s\n", argv[2]); return 2; }
    long runs = atol(argv[3]);
    if (runs < 1) runs = 1;
    struct consts k = make_consts();
    struct metrics m[LANES];
    volatile double sink = 0.0;
    /* As `ppsmc bench` times: 51 repeats of a batch lasting about 2 ms (so that most
     * repeats fit in one scheduler slice on a shared machine), the median time per
     * run-step; at most RUNS runs (or batches of 8) per repeat. */
    enum { REPEATS = 51 };
    double per[REPEATS];
    /* `fixed`: exactly RUNS runs (or batches of 8) and nothing else, so that a caller
     * can time the whole process, as it times paper_runs doing the same work. */
    int fixed = argc > 4 && strcmp(argv[4], "fixed") == 0;
    double t0 = now();
    for (int i = 0; i < (fixed ? 0 : 4); i++) {
        if (batch) run_batch(law, &k, m);
        else m[0] = run_scalar(law, &k);
        sink += m[0].j_u;
    }
    double first = (now() - t0) / 4.0;
    long per_repeat = (long)(2e-3 / (first > 1e-7 ? first : 1e-7));
    if (per_repeat > runs) per_repeat = runs;
    if (per_repeat < 1) per_repeat = 1;
    int lane_mismatch = 0;
    double ns;
    if (fixed) {
        t0 = now();
        for (long i = 0; i < runs; i++) {
            if (batch) run_batch(law, &k, m);
            else m[0] = run_scalar(law, &k);
            sink += m[0].j_u;
        }
        ns = (now() - t0) / ((double)runs * (batch ? LANES : 1) * NSTEPS) * 1e9;
    }
    for (int r = 0; r < (fixed ? 0 : REPEATS); r++) {
        t0 = now();
        for (long i = 0; i < per_repeat; i++) {
            if (batch) run_batch(law, &k, m);
            else m[0] = run_scalar(law, &k);
            sink += m[0].j_u;
        }
        double runs_done = (double)per_repeat * (batch ? LANES : 1);
        per[r] = (now() - t0) / (runs_done * NSTEPS) * 1e9;
    }
    if (batch)
        for (int i = 1; i < LANES; i++)
            if (memcmp(&m[i], &m[0], sizeof m[0]) != 0) lane_mismatch = 1;
    if (!fixed) {
        qsort(per, REPEATS, sizeof per[0], cmp);
        ns = per[REPEATS / 2];
    }
    struct metrics x = m[0];
    printf("{\"impl\": \"c_%s\", \"law\": \"%s\", \"ns_per_step\": %.3f, \"lanes_agree\": %s, "
           "\"J_u\": %.17e, \"J_peak\": %.17e, \"J_viol\": %.17e, \"IAE\": %.17e, \"ISE\": %.17e, "
           "\"peak_u\": %.17e, \"chattering\": %.17e, \"saturated_fraction\": %.17e, "
           "\"reaching_time\": %.17e}\n",
           argv[1], argv[2], ns, lane_mismatch ? "false" : "true", x.j_u,
           x.j_peak, x.j_viol, x.iae, x.ise, x.peak_u, x.tv / x.duration,
           (double)x.n_sat / (double)x.n, x.reach);
    return 0;
}
