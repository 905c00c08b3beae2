/* fofa_loop.c: one closed loop of hydroservo written in C, as a measuring instrument.
 *
 * It is the package's compiled loop (src/hydroservo/simulation/kernel.py, run_one, with the FOFA
 * and ideal-valve kernels it inlines) for one case only,
 *
 *   hs.simulate_batch(hs.PlantParams(), hs.FOFA(), "sine2", 20.0, keep="metrics", seeds=range(1), threads=1)
 *
 * with the same floating-point operations in the same order (Python's left-to-right evaluation,
 * no fused multiply-adds: build with -ffp-contract=off), so that its accumulator equals the
 * package's bit for bit. It is not a second implementation of the package: it takes only the
 * code paths of that case, and refuses any input that would need another (need() below):
 *   FOFA: the offset blend (reach_time > 0), explicit super-twisting, the Taylor observer step,
 *         the composite adaptation law, the projection;
 *   plant: the ideal valve, RK4 with zero-order hold over nsub substeps, the pressure-limit
 *          refinement, the end stop, the state checks;
 *   loop: noise-free, delay 0, metrics only, one whole segment, no load force.
 * Every number it uses is read from the files benchmarks/c_loop.py writes: the parameter arrays,
 * the reference rows and the input tables exactly as the package's loop receives them.
 *
 * benchmarks/c_loop.py builds it, checks it against the package and times the two side by side;
 * tests/test_c_loop.py checks it bit for bit where a C compiler is installed.
 *
 * Run:  fofa_loop R DATADIR [TRACE_FILE]
 *       prints the accumulator (ACC i name %a), n_valid, status, then the timing of R repeats;
 *       with TRACE_FILE, also writes (y_m, u) of every sample as doubles.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ---- slots (FOFA.SLOTS, PlantParams.SLOTS, summary.ACC_NAMES, fofa.X) ---- */
enum { C_reach_time = 0, C_gamma = 1, C_theta0 = 4, C_theta_min = 7, C_theta_max = 10, C_discretisation = 13,
       C_Ps = 14, C_u_max = 15, C_k1 = 16, C_k2 = 17, C_c1 = 18, C_c2 = 19, C_L = 20, C_beta1 = 21, C_beta2 = 22,
       C_st_discretisation = 23, C_eps = 24, C_lam = 25, C_v = 26, C_adaptation = 30, C_gamma_pe = 31,
       C_pe_filter = 34, C_pe_norm = 35, C_pe_dead_zone = 36, C_s_dead_zone = 37, C_pe_reach_gate = 38,
       C_sigma = 39, C_L_quarter = 40, C_L_third = 41, C_L_half = 42, C_theta_scale_1 = 43, C_theta_scale_2 = 44,
       C_theta_scale_3 = 45, N_CP = 46 };
enum { P_m = 0, P_A = 1, P_Vt = 2, P_beta_e = 3, P_Ct = 4, P_kt = 5, P_Ps = 6, P_B = 7, P_u_max = 8, P_stroke = 9,
       P_inv_m = 10, P_pressure_gain = 11, P_theta_factor = 12, P_half_stroke = 13, N_PP = 14 };
enum { A_n, A_max_abs_e, A_k_peak, A_peak_e, A_sum_e2, A_final_e, A_n_steady, A_steady_max_abs_e, A_steady_min_e,
       A_steady_max_e, A_max_abs_u, A_n_sat, A_tv, A_tv_steady, A_n_du_steady, A_theta1_min, A_theta1_final,
       A_theta2_final, A_theta3_final, A_n_theta1_floor, N_ACC };
static const char *ACC_NAMES[N_ACC] = {
    "n", "max_abs_e", "k_peak", "peak_e", "sum_e2", "final_e", "n_steady", "steady_max_abs_e", "steady_min_e",
    "steady_max_e", "max_abs_u", "n_sat", "tv", "tv_steady", "n_du_steady", "theta1_min", "theta1_final",
    "theta2_final", "theta3_final", "n_theta1_floor"};
/* hydroservo.status codes */
enum { ST_OK = 0, ST_PRESSURE_LIMIT = 1, ST_THETA1_NONPOSITIVE = 2, ST_NONFINITE = 3, ST_POSITION_LIMIT = 4,
       ST_END_STOP = 5, ST_LOST_TRACKING = 6 };

typedef struct {
    double cp[N_CP], pp[N_PP];
    const double *ref;   /* n x 4 */
    const double *flow;  /* flow table, half-sub-step grid */
    long n, n_total, nsub, steady_from;
    double dt, position_limit, tracking_bound, sat_level, th1_floor, flow_scale, x0[3];
} Case;

/* ---- small kernels (cylinder.py, observers.py) ---- */
/* sign of eq. (4) */
static inline double sign_(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }
static inline double saturate(double u, double u_max) { return u > u_max ? u_max : (u < -u_max ? -u_max : u); }
static inline double spow(double x, double a) { return pow(fabs(x), a) * sign_(x); }
static inline double spow_half(double x) { return sqrt(fabs(x)) * sign_(x); }
static inline double spow_three_quarters(double x) {
    double r = sqrt(fabs(x));
    return r * sqrt(r) * sign_(x);
}
static inline double dead_zone(double x, double width) {
    if (x > width) return x - width;
    if (x < -width) return x + width;
    return 0.0;
}
static inline double pymax0(double v) { return v > 0.0 ? v : 0.0; } /* numba max(0.0, v): select(v > 0.0, v, 0.0) */

/* valve_root(u, p_load, p_supply, floor): R = sqrt(Ps - sign(u) P_L) of eq. (5); returns R, sets *ok */
static inline double valve_root(double u, double p_load, double p_supply, double floor_, int *ok) {
    double arg = p_supply - sign_(u) * p_load;
    *ok = !(arg < 0.0);
    if (arg < floor_) arg = floor_;
    return sqrt(arg);
}

/* plant_rhs: (ẏ, ÿ, Ṗ_L, ok) of eqs. (1), (2) and (5) */
static inline void plant_rhs(double v, double p_load, double opening, double force, double flow_error,
                             const double *p, double *dy, double *dv, double *dp, int *ok) {
    double root = valve_root(opening, p_load, p[P_Ps], 0.0, ok);
    double q_load = p[P_kt] * opening * root;
    double acc = (p[P_A] * p_load - p[P_B] * v + force) * p[P_inv_m];
    double dpl = p[P_pressure_gain] * (-p[P_A] * v - p[P_Ct] * p_load + flow_error + q_load);
    *dy = v; *dv = acc; *dp = dpl;
}

static inline int rk4_step(double *y, double *v, double *pl, double a0, double am, double a1, double f0, double fm,
                           double f1, double q0, double qm, double q1, double h, const double *p) {
    double k1y, k1v, k1p, k2y, k2v, k2p, k3y, k3v, k3p, k4y, k4v, k4p;
    int ok1, ok2, ok3, ok4;
    double y0 = *y, v0 = *v, p0 = *pl;
    plant_rhs(v0, p0, a0, f0, q0, p, &k1y, &k1v, &k1p, &ok1);
    double hh = 0.5 * h;
    plant_rhs(v0 + hh * k1v, p0 + hh * k1p, am, fm, qm, p, &k2y, &k2v, &k2p, &ok2);
    plant_rhs(v0 + hh * k2v, p0 + hh * k2p, am, fm, qm, p, &k3y, &k3v, &k3p, &ok3);
    plant_rhs(v0 + h * k3v, p0 + h * k3p, a1, f1, q1, p, &k4y, &k4v, &k4p, &ok4);
    /* (the y argument of plant_rhs is unused: y + hh*k1y etc. are dead in numba too) */
    double s = h / 6.0;
    double yn = y0 + s * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
    double vn = v0 + s * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    double pn = p0 + s * (k1p + 2.0 * k2p + 2.0 * k3p + k4p);
    *y = yn; *v = vn; *pl = pn;
    return ok1 && ok2 && ok3 && ok4 && fabs(pn) < p[P_Ps];
}

static inline double lerp3(double x0, double xm, double x1, double s) {
    if (s <= 0.5) return x0 + (xm - x0) * (2.0 * s);
    return xm + (x1 - xm) * (2.0 * s - 1.0);
}

#define REFINE_LEVELS 10
/* the refinement of rk4_checked: rarely taken, kept out of line */
static __attribute__((noinline, cold)) int rk4_refine(double *y, double *v, double *pl, double a0, double am,
                                                      double a1, double f0, double fm, double f1, double q0,
                                                      double qm, double q1, double h, const double *p) {
    int ok = 0;
    for (int level = 1; level <= REFINE_LEVELS; level++) {
        long parts = 1L << level;
        double yy = *y, vv = *v, pp = *pl;
        for (long i = 0; i < parts; i++) {
            double s0 = (double)i / (double)parts, s1 = (double)(i + 1) / (double)parts;
            double sm = 0.5 * (s0 + s1);
            ok = rk4_step(&yy, &vv, &pp, lerp3(a0, am, a1, s0), lerp3(a0, am, a1, sm), lerp3(a0, am, a1, s1),
                          lerp3(f0, fm, f1, s0), lerp3(f0, fm, f1, sm), lerp3(f0, fm, f1, s1),
                          lerp3(q0, qm, q1, s0), lerp3(q0, qm, q1, sm), lerp3(q0, qm, q1, s1), h / (double)parts, p);
            if (!ok) break;
        }
        if (ok) { *y = yy; *v = vv; *pl = pp; return 1; }
    }
    return 0; /* y, v, pl unchanged */
}

static inline int rk4_checked(double *y, double *v, double *pl, double a0, double am, double a1, double f0,
                              double fm, double f1, double q0, double qm, double q1, double h, const double *p) {
    double yn = *y, vn = *v, pn = *pl;
    if (rk4_step(&yn, &vn, &pn, a0, am, a1, f0, fm, f1, q0, qm, q1, h, p)) {
        *y = yn; *v = vn; *pl = pn;
        return 1;
    }
    return rk4_refine(y, v, pl, a0, am, a1, f0, fm, f1, q0, qm, q1, h, p);
}

/* input_at with scale != 0 (flow); the force table has scale 0: input 0.0, never read */
static inline double input_at(long g, const double *table, double scale) {
    if (scale == 0.0) return 0.0;
    return scale * table[g];
}

static inline void blend7(double tau, double *b0, double *b1, double *b2, double *b3) {
    if (tau <= 0.0) { *b0 = 0.0; *b1 = 0.0; *b2 = 0.0; *b3 = 0.0; return; }
    if (tau >= 1.0) { *b0 = 1.0; *b1 = 0.0; *b2 = 0.0; *b3 = 0.0; return; }
    double t2 = tau * tau;
    double t3 = t2 * tau;
    double t4 = t3 * tau;
    *b0 = t4 * (35.0 - 84.0 * tau + 70.0 * t2 - 20.0 * t3);
    *b1 = t3 * (140.0 - 420.0 * tau + 420.0 * t2 - 140.0 * t3);
    *b2 = t2 * (420.0 - 1680.0 * tau + 2100.0 * t2 - 840.0 * t3);
    *b3 = tau * (840.0 - 5040.0 * tau + 8400.0 * t2 - 4200.0 * t3);
}

/* ---- the loop (kernel.run_one), everything in locals ---- */
static inline __attribute__((always_inline)) long run_loop(const Case *c, double *acc_out, int *status_out,
                                                           double *trace) {
    const double *cp = c->cp, *pp = c->pp, *ref = c->ref;
    const double dt = c->dt;
    const long n = c->n, nsub = c->nsub;
    /* controller state (fofa.X) */
    double x1h = 0, x2h = 0, x3h = 0, x4h = 0, th1 = 0, th2 = 0, th3 = 0, un = 0;
    double blend_k = 0, blend_d0 = 0, zf_s = 0, pf1_s = 0, pf2_s = 0, pf3_s = 0;
    /* plant state */
    double x0 = c->x0[0], x1 = c->x0[1], x2 = c->x0[2];
    /* accumulator: reset() */
    double a[N_ACC];
    for (int i = 0; i < N_ACC; i++) a[i] = 0.0;
    a[A_steady_min_e] = INFINITY;
    a[A_steady_max_e] = -INFINITY;
    a[A_theta1_min] = INFINITY;
    a[A_theta1_final] = NAN;
    a[A_theta2_final] = NAN;
    a[A_theta3_final] = NAN;
    double u_prev = 0.0;
    long n_valid = n;
    int code = ST_OK;
    const double lip = cp[C_L], c1 = cp[C_c1], c2 = cp[C_c2], t_reach = cp[C_reach_time];
    for (long k = 0; k < n; k++) {
        double y_m = x0, p_m = x2; /* 1. measure (outputs) */
        if (k == 0) { /* fofa_init */
            x1h = y_m; x2h = 0.0; x3h = 0.0; x4h = 0.0;
            th1 = cp[C_theta0]; th2 = cp[C_theta0 + 1]; th3 = cp[C_theta0 + 2];
            un = 0.0;
            blend_k = 0.0; blend_d0 = 0.0; zf_s = 0.0; pf1_s = 0.0; pf2_s = 0.0; pf3_s = 0.0;
        }
        const double th1_k = th1, th2_k = th2, th3_k = th3; /* θ̂ before the update */
        /* ---- 3. control: fofa_step ---- */
        double xd = ref[4 * k], xd1 = ref[4 * k + 1], xd2 = ref[4 * k + 2], xd3 = ref[4 * k + 3];
        /* offset_blend (t_reach > 0 checked at start) */
        {
            double kk = blend_k;
            if (kk == 0.0) blend_d0 = x1h - xd;
            double d0 = blend_d0;
            if (kk < 0.0) {
                double z = d0 * 0.0;
                xd = xd + z; xd1 = xd1 - z; xd2 = xd2 - z; xd3 = xd3 - z;
            } else {
                double tau = kk * dt / t_reach;
                blend_k = tau < 1.0 ? kk + 1.0 : -1.0;
                double b0, b1, b2, b3;
                blend7(tau, &b0, &b1, &b2, &b3);
                double nxd = xd + d0 * (1.0 - b0);
                double nxd1 = xd1 - d0 * b1 / t_reach;
                double nxd2 = xd2 - d0 * b2 / (t_reach * t_reach);
                double nxd3 = xd3 - d0 * b3 / (t_reach * t_reach * t_reach);
                xd = nxd; xd1 = nxd1; xd2 = nxd2; xd3 = nxd3;
            }
        }
        /* levant_upper: eq. (16), lines 1-2 */
        double r1 = -cp[C_v] * cp[C_L_quarter] * spow_three_quarters(x1h - y_m) + x2h;
        double r2 = -cp[C_v + 1] * cp[C_L_third] * spow(x2h - r1, 2.0 / 3.0) + x3h;
        /* backstepping_errors: eq. (17) */
        double k1 = cp[C_k1], k2 = cp[C_k2];
        double e1 = x1h - xd;
        double x4eq = xd1 - k1 * e1;
        double e2 = x2h - x4eq;
        double de1 = r1 - xd1;
        double dx4eq = xd2 - k1 * de1;
        double x5eq = dx4eq - k2 * e2;
        double e3 = x3h - x5eq;
        double de2 = r2 - dx4eq;
        double dx5eq = xd3 - k1 * (r2 - xd2) - k2 * de2;
        double s = c1 * e1 + c2 * e2 + e3; /* eq. (20) */
        double root_s = spow_half(s);
        double num = th2 * x2h + th3 * x3h - x4h - c1 * de1 - c2 * de2 + dx5eq;
        /* eq. (21): explicit super-twisting (checked at start) */
        num = num + un - cp[C_beta1] * root_s;
        double un_next = un - dt * cp[C_beta2] * sign_(s) / 2.0;
        if (th1 <= 0.0) { n_valid = k; code = ST_THETA1_NONPOSITIVE; break; }
        int okr;
        double root = valve_root(num, p_m, cp[C_Ps], 1e-6 * cp[C_Ps], &okr); /* controller_root */
        double u = saturate(num / (th1 * root), cp[C_u_max]);
        double phi1 = root * u, phi2 = -x2h, phi3 = -x3h; /* regressor */
        double model = th1 * phi1 + th2 * phi2 + th3 * phi3;
        /* levant_lower: eq. (16), lines 3-4 */
        double r3 = model - cp[C_v + 2] * cp[C_L_half] * spow_half(x3h - r2) + x4h;
        double r4 = -cp[C_v + 3] * lip * sign_(x4h - (r3 - model));
        /* observer_update, Taylor (checked at start) */
        {
            double ox3h = x3h, ox4h = x4h;
            double n0 = x1h + dt * r1;
            double n1 = x2h + dt * r2;
            double n2 = x3h + dt * r3;
            double n3 = x4h + dt * r4;
            double jerk = model + ox4h;
            n0 += 0.5 * dt * dt * ox3h + dt * dt * dt / 6.0 * jerk;
            n1 += 0.5 * dt * dt * jerk;
            x1h = n0; x2h = n1; x3h = n2; x4h = n3;
            /* the old x4h is still needed by composite_rate: kept in ox4h */
            /* ---- adaptation: w of Theorem 1 / eq. (A14), composite_rate ---- */
            double eps = cp[C_eps];
            double w = root_s * (cp[C_lam] + 4.0 * eps * eps) - 4.0 * un * eps;
            double aa = 1.0 - exp(-cp[C_pe_filter] * dt);
            double zf = zf_s + aa * (ox4h - zf_s);
            double pf1 = pf1_s + aa * (phi1 - pf1_s);
            double pf2 = pf2_s + aa * (phi2 - pf2_s);
            double pf3 = pf3_s + aa * (phi3 - pf3_s);
            zf_s = zf; pf1_s = pf1; pf2_s = pf2; pf3_s = pf3;
            if (fabs(s) < cp[C_s_dead_zone]) w = 0.0;
            double q1 = cp[C_theta_scale_1], q2 = cp[C_theta_scale_2], q3 = cp[C_theta_scale_3];
            double psi1 = q1 * pf1, psi2 = q2 * pf2, psi3 = q3 * pf3;
            double g = dead_zone(zf, cp[C_pe_dead_zone]) / (cp[C_pe_norm] + psi1 * psi1 + psi2 * psi2 + psi3 * psi3);
            double s_gate = cp[C_pe_reach_gate];
            if (s_gate > 0.0) g *= pymax0(1.0 - fabs(s) / s_gate);
            double sig = cp[C_sigma];
            double rate[3];
            rate[0] = cp[C_gamma] * phi1 * w + q1 * cp[C_gamma_pe] * psi1 * g - sig * (th1 - cp[C_theta0]);
            rate[1] = cp[C_gamma + 1] * phi2 * w + q2 * cp[C_gamma_pe + 1] * psi2 * g - sig * (th2 - cp[C_theta0 + 1]);
            rate[2] = cp[C_gamma + 2] * phi3 * w + q3 * cp[C_gamma_pe + 2] * psi3 * g - sig * (th3 - cp[C_theta0 + 2]);
            /* projected_euler_kernel: eqs. (13)-(14) */
            double th[3] = {th1, th2, th3};
            for (int i = 0; i < 3; i++) {
                double r = rate[i];
                double hi = cp[C_theta_max + i], lo = cp[C_theta_min + i];
                if ((th[i] >= hi && r > 0.0) || (th[i] <= lo && r < 0.0)) r = 0.0;
                double t = th[i] + dt * r;
                if (t > hi) t = hi;
                else if (t < lo) t = lo;
                th[i] = t;
            }
            th1 = th[0]; th2 = th[1]; th3 = th[2];
        }
        un = un_next;
        double aux = s;
        /* ---- back in the loop ---- */
        if (!(isfinite(u) && isfinite(aux))) { n_valid = k; code = ST_NONFINITE; break; }
        if (trace) { trace[2 * k] = y_m; trace[2 * k + 1] = u; }
        double e = x0 - ref[4 * k]; /* 4. summarise: accumulate() */
        {
            double ae = fabs(e);
            int steady = k >= c->steady_from;
            a[A_n] += 1.0;
            if (ae > a[A_max_abs_e] || k == 0) {
                a[A_max_abs_e] = ae;
                a[A_k_peak] = (double)k;
                a[A_peak_e] = e;
            }
            a[A_sum_e2] += e * e;
            a[A_final_e] = e;
            double au = fabs(u);
            if (au > a[A_max_abs_u]) a[A_max_abs_u] = au;
            if (au >= c->sat_level) a[A_n_sat] += 1.0;
            if (k > 0) {
                double du = fabs(u - u_prev);
                a[A_tv] += du;
                if (steady) {
                    a[A_tv_steady] += du;
                    a[A_n_du_steady] += 1.0;
                }
            }
            if (steady) {
                a[A_n_steady] += 1.0;
                if (ae > a[A_steady_max_abs_e]) a[A_steady_max_abs_e] = ae;
                if (e < a[A_steady_min_e]) a[A_steady_min_e] = e;
                if (e > a[A_steady_max_e]) a[A_steady_max_e] = e;
            }
            /* has_theta */
            if (th1_k < a[A_theta1_min]) a[A_theta1_min] = th1_k;
            if (th1_k <= c->th1_floor) a[A_n_theta1_floor] += 1.0;
            a[A_theta1_final] = th1_k;
            a[A_theta2_final] = th2_k;
            a[A_theta3_final] = th3_k;
        }
        if (fabs(e) > c->tracking_bound) { n_valid = k + 1; code = ST_LOST_TRACKING; break; }
        if (k == c->n_total - 1) break;
        double u_applied = u; /* 5. hold and integrate (delay 0) */
        u_prev = u;
        /* sample_step */
        {
            double av = saturate(u_applied, pp[P_u_max]);
            double h = dt / (double)nsub;
            double yy = x0, vel = x1, pl = x2;
            int pstat = ST_OK;
            for (long j = 0; j < nsub; j++) {
                long g = 2 * (k * nsub + j);
                double f0 = 0.0, fm = 0.0, f1 = 0.0; /* force_scale == 0 (checked at start) */
                double q0 = input_at(g, c->flow, c->flow_scale), qm = input_at(g + 1, c->flow, c->flow_scale),
                       q1 = input_at(g + 2, c->flow, c->flow_scale);
                if (!rk4_checked(&yy, &vel, &pl, av, av, av, f0, fm, f1, q0, qm, q1, h, pp)) {
                    pstat = ST_PRESSURE_LIMIT;
                    break;
                }
                if (fabs(yy) >= pp[P_half_stroke]) {
                    x0 = yy; x1 = vel; x2 = pl;
                    pstat = ST_END_STOP;
                    break;
                }
            }
            if (pstat == ST_OK) { x0 = yy; x1 = vel; x2 = pl; }
            if (pstat != ST_OK) { n_valid = k + 1; code = pstat; break; }
        }
        /* check_state */
        if (!(isfinite(x0) && isfinite(x1) && isfinite(x2))) { n_valid = k + 1; code = ST_NONFINITE; break; }
        if (fabs(x0) > c->position_limit) { n_valid = k + 1; code = ST_POSITION_LIMIT; break; }
    }
    for (int i = 0; i < N_ACC; i++) acc_out[i] = a[i];
    *status_out = code;
    return n_valid;
}

static __attribute__((noinline)) long run_metrics(const Case *c, double *acc, int *status) {
    return run_loop(c, acc, status, NULL);
}
static __attribute__((noinline)) long run_traced(const Case *c, double *acc, int *status, double *trace) {
    return run_loop(c, acc, status, trace);
}

/* ---- I/O ---- */
static double *read_doubles(const char *dir, const char *name, long *count) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "rb");
    if (!f) { perror(path); exit(2); }
    fseek(f, 0, SEEK_END);
    long bytes = ftell(f);
    fseek(f, 0, SEEK_SET);
    long m = bytes / 8;
    double *buf = malloc((size_t)(m > 0 ? m : 1) * 8);
    if (m > 0 && fread(buf, 8, (size_t)m, f) != (size_t)m) { perror(path); exit(2); }
    fclose(f);
    *count = m;
    return buf;
}

static void need(int cond, const char *what) {
    if (!cond) { fprintf(stderr, "this port does not take the path: %s\n", what); exit(3); }
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    int R = argc > 1 ? atoi(argv[1]) : 21;
    const char *dir = argc > 2 ? argv[2] : ".";
    const char *trace_path = argc > 3 ? argv[3] : NULL;
    long m;
    double *meta = read_doubles(dir, "meta.bin", &m);
    need(m == 24, "meta.bin of 24 values");
    /* META order of dump.py */
    Case c;
    c.n = (long)meta[0]; c.dt = meta[1]; c.nsub = (long)meta[2];
    long delay = (long)meta[3];
    c.position_limit = meta[4]; c.tracking_bound = meta[5]; c.steady_from = (long)meta[6];
    c.sat_level = meta[7]; c.th1_floor = meta[8];
    double force_scale = meta[9];
    c.flow_scale = meta[10];
    double noise_y = meta[11], noise_p = meta[12];
    c.x0[0] = meta[13]; c.x0[1] = meta[14]; c.x0[2] = meta[15];
    long k0 = (long)meta[16]; c.n_total = (long)meta[17];
    long log_every = (long)meta[18];
    need((long)meta[23] == N_ACC, "N_ACC = 20");
    long ncp, npp, nref, nflow;
    double *cpv = read_doubles(dir, "cp.bin", &ncp), *ppv = read_doubles(dir, "pp.bin", &npp);
    need(ncp == N_CP && npp == N_PP, "FOFA (46) / PlantParams (14) layouts");
    memcpy(c.cp, cpv, sizeof c.cp);
    memcpy(c.pp, ppv, sizeof c.pp);
    c.ref = read_doubles(dir, "ref.bin", &nref);
    need(nref == 4 * c.n, "ref of n x 4");
    c.flow = read_doubles(dir, "flow.bin", &nflow);
    need(nflow == 2 * (c.n - 1) * c.nsub + 1 || c.flow_scale == 0.0, "flow table on the half-sub-step grid");
    need(delay == 0, "delay_samples = 0");
    need(noise_y == 0.0 && noise_p == 0.0, "noise-free");
    need(k0 == 0 && c.n_total == c.n, "one whole segment (not streamed)");
    need(log_every == 0, "metrics only");
    need(force_scale == 0.0, "no force table");
    need(c.cp[C_reach_time] > 0.0, "reach_time > 0 (offset blend on)");
    need((int)c.cp[C_st_discretisation] == 0, "explicit super-twisting");
    need((int)c.cp[C_discretisation] == 1, "Taylor observer step");
    need((int)c.cp[C_adaptation] == 1, "composite adaptation");

    double acc[N_ACC];
    int status;
    long nv;
    if (trace_path) {
        double *trace = calloc((size_t)(2 * c.n), sizeof(double));
        nv = run_traced(&c, acc, &status, trace);
        FILE *f = fopen(trace_path, "wb");
        fwrite(trace, sizeof(double), (size_t)(2 * nv), f);
        fclose(f);
        free(trace);
    }
    nv = run_metrics(&c, acc, &status);
    for (int i = 0; i < N_ACC; i++) printf("ACC %d %s %a\n", i, ACC_NAMES[i], acc[i]);
    printf("N_VALID %ld\nSTATUS %d\n", nv, status);

    if (R > 0) {
        double *ns = malloc(sizeof(double) * (size_t)R);
        double sink = 0.0;
        for (int r = 0; r < R; r++) {
            struct timespec t0, t1;
            double a2[N_ACC];
            int st2;
            clock_gettime(CLOCK_MONOTONIC, &t0);
            run_metrics(&c, a2, &st2);
            clock_gettime(CLOCK_MONOTONIC, &t1);
            ns[r] = (double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec);
            sink += a2[A_sum_e2];
            if (memcmp(a2, acc, sizeof acc) != 0) { fprintf(stderr, "repeat %d differs\n", r); return 4; }
        }
        qsort(ns, (size_t)R, sizeof(double), cmp_double);
        double per = (double)(c.n - 1); /* samples integrated (40,000), the denominator side_by_side.py uses */
        printf("TIMING repeats %d samples_per_repeat %ld median_ns_per_sample %.3f min_ns_per_sample %.3f\n", R,
               c.n - 1, ns[R / 2] / per, ns[0] / per);
        if (sink == 12345.678) printf("#\n");
        free(ns);
    }
    return 0;
}
