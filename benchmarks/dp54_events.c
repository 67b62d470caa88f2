/* C reference of the project's integration scheme (runtime/integrator.py), for the benchmark only.
 *
 * The same Dormand-Prince 5(4) step, Shampine dense output, step-size control, wall-clearance
 * test, event search and bisection, impact law and chatter/carry logic, line for line. The model
 * functions come from model.h, which the benchmark emits from derivation/model.py with SymPy's C
 * printer (no physics is typed here). Reads cases on stdin, one per line:
 *   x1 y1 x2 y2 mode alpha beta gamma d0 rm chi T t0 dt n rtol atol max_events
 * and prints, per case: amplitude (half peak-to-peak of the sampled x1), impacts, steps, status,
 * the case's integration time in seconds (clock_gettime around integrate only), the final state;
 * then the total integration time in seconds on the last line. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "model.h"

enum { FREE = 0, CARRIED_RIGHT = 1, CARRIED_LEFT = 2, NO_DAMPER = 3 };
enum { OK = 0, MAX_EVENTS = 1, MAX_STEPS = 2, STEP_UNDERFLOW = 3 };
#define EVENT_TOL 1e-12
#define SAMPLES_PER_STEP 8

static const double A[6][5] = {
    {0, 0, 0, 0, 0},
    {1.0 / 5, 0, 0, 0, 0},
    {3.0 / 40, 9.0 / 40, 0, 0, 0},
    {44.0 / 45, -56.0 / 15, 32.0 / 9, 0, 0},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729, 0},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656}};
static const double B[6] = {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84};
static const double E[7] = {-71.0 / 57600, 0, 71.0 / 16695, -71.0 / 1920, 17253.0 / 339200, -22.0 / 525, 1.0 / 40};
static const double P[7][4] = {
    {1, -8048581381.0 / 2820520608, 8663915743.0 / 2820520608, -12715105075.0 / 11282082432},
    {0, 0, 0, 0},
    {0, 131558114200.0 / 32700410799, -68118460800.0 / 10900136933, 87487479700.0 / 32700410799},
    {0, -1754552775.0 / 470086768, 14199869525.0 / 1410260304, -10690763975.0 / 1880347072},
    {0, 127303824393.0 / 49829197408, -318862633887.0 / 49829197408, 701980252875.0 / 199316789632},
    {0, -282668133.0 / 205662961, 2019193451.0 / 616988883, -1453857185.0 / 822651844},
    {0, 40617522.0 / 29380423, -110615467.0 / 29380423, 69997945.0 / 29380423}};

static void rhs(int mode, const double *y, const double *par, double *out) {
    if (mode == FREE || mode == NO_DAMPER) free_flight_rhs(y, par, out);
    else carried_rhs(y, par, out);
}

static void dense(const double *y0, double K[7][4], double h, double th, double *out) {
    /* the interpolation weights b_i(theta) once (Horner), shared by the four components */
    double b[7];
    for (int i = 0; i < 7; i++) b[i] = th * (P[i][0] + th * (P[i][1] + th * (P[i][2] + th * P[i][3])));
    for (int j = 0; j < 4; j++)
        out[j] = y0[j] + h * (K[0][j] * b[0] + K[2][j] * b[2] + K[3][j] * b[3] + K[4][j] * b[4] + K[5][j] * b[5] +
                              K[6][j] * b[6]);
}

static double guard(int mode, const double *y, const double *par, int which) {
    if (mode == FREE) {
        double g[2];
        wall_gaps(y, par, g);
        return which == 0 ? g[0] : g[1];
    }
    double f = carried_contact_force(y, par);
    return mode == CARRIED_RIGHT ? -f : f;
}

static double guard_rate(int mode, const double *y, int which) {
    if (mode != FREE) return 0.0;
    return which == 0 ? -(y[3] - y[1]) : -(y[1] - y[3]);
}

static double g_at(int mode, const double *y0, double K[7][4], double h, double th, const double *par, int which,
                   double *tmp) {
    dense(y0, K, h, th, tmp);
    return guard(mode, tmp, par, which);
}

static int clear_of_wall(const double *y0, const double *y1, double K[7][4], double h, const double *par, int which) {
    double g0 = guard(FREE, y0, par, which), g1 = guard(FREE, y1, par, which);
    if (g1 <= 0.0) return 0;
    double r = fmax(fabs(y0[3] - y0[1]), fabs(y1[3] - y1[1])) + h * fmax(fabs(K[0][1]), fabs(K[6][1]));
    return g0 > 1.5 * h * r;
}

static double find_crossing(int mode, const double *y0, double K[7][4], double h, const double *par, int which,
                            double *tmp) {
    int ns = SAMPLES_PER_STEP;
    dense(y0, K, h, 0.0, tmp);
    double r_prev = guard_rate(mode, tmp, which), th_prev = 0.0;
    for (int j = 1; j <= ns; j++) {
        double th = (double)j / ns;
        double g = g_at(mode, y0, K, h, th, par, which, tmp);
        double r = guard_rate(mode, tmp, which);
        double lo = -1, hi = -1;
        if (g < 0.0) {
            lo = th_prev; hi = th;
        } else if (mode == FREE && r_prev < 0.0 && r > 0.0) {
            double a = th_prev, b = th;
            for (int k = 0; k < 60; k++) {
                double m = 0.5 * (a + b);
                dense(y0, K, h, m, tmp);
                if (guard_rate(mode, tmp, which) < 0.0) a = m; else b = m;
                if ((b - a) * h < EVENT_TOL) break;
            }
            if (g_at(mode, y0, K, h, b, par, which, tmp) < 0.0) { lo = th_prev; hi = b; }
        }
        if (hi > 0.0) {
            for (int k = 0; k < 200; k++) {
                if ((hi - lo) * h < EVENT_TOL) break;
                double m = 0.5 * (lo + hi);
                if (g_at(mode, y0, K, h, m, par, which, tmp) < 0.0) hi = m; else lo = m;
            }
            return hi;
        }
        r_prev = r; th_prev = th;
    }
    return -1.0;
}

/* returns status; fills x1 samples (NaN where not reached), *nimp, *steps */
static int integrate(double *y, int mode, double t_end, double t_s0, double dt_s, long n_s, const double *par,
                     double rtol, double atol, double max_step, long max_events, long max_steps, double chatter_speed,
                     double *x1s, long *nimp_out, long *steps_out) {
    double t = 0, h = fmin(0.01, max_step), K[7][4], ynew[4], ytmp[4], tmp[4], f[4];
    long nev = 0, k_next = 0, steps = 0, nimp = 0;
    int status = OK, last_wall = 0;
    double last_wall_t = -1e300;
    for (long i = 0; i < n_s; i++) x1s[i] = NAN;
    rhs(mode, y, par, f);
    while (t < t_end) {
        if (steps >= max_steps) { status = MAX_STEPS; break; }
        h = fmin(fmin(h, t_end - t), max_step);
        if (h < 1e-14) { if (t_end - t < 1e-12) break; status = STEP_UNDERFLOW; break; }
        for (int j = 0; j < 4; j++) K[0][j] = f[j];
        for (int s = 1; s < 6; s++) {
            for (int j = 0; j < 4; j++) {
                double acc = 0;
                for (int i = 0; i < s; i++) acc += A[s][i] * K[i][j];
                ytmp[j] = y[j] + h * acc;
            }
            rhs(mode, ytmp, par, K[s]);
        }
        for (int j = 0; j < 4; j++) {
            double acc = 0;
            for (int i = 0; i < 6; i++) acc += B[i] * K[i][j];
            ynew[j] = y[j] + h * acc;
        }
        rhs(mode, ynew, par, K[6]);
        double err = 0;
        for (int j = 0; j < 4; j++) {
            double e = 0;
            for (int i = 0; i < 7; i++) e += E[i] * K[i][j];
            double sc = atol + rtol * fmax(fabs(y[j]), fabs(ynew[j]));
            err += (h * e / sc) * (h * e / sc);
        }
        err = sqrt(err / 4);
        steps++;
        if (err > 1.0) { h *= fmax(0.2, 0.9 * pow(err, -0.2)); continue; }
        double theta_ev = -1; int which_ev = -1;
        if (mode != NO_DAMPER) {
            int nguard = mode == FREE ? 2 : 1;
            for (int which = 0; which < nguard; which++) {
                if (mode == FREE && clear_of_wall(y, ynew, K, h, par, which)) continue;
                double th = find_crossing(mode, y, K, h, par, which, tmp);
                if (th > 0.0 && (theta_ev < 0.0 || th < theta_ev)) { theta_ev = th; which_ev = which; }
            }
        }
        double t_stop = theta_ev < 0.0 ? t + h : t + theta_ev * h;
        while (k_next < n_s && t_s0 + k_next * dt_s <= t_stop) {
            double ts = t_s0 + k_next * dt_s;
            if (ts >= t) { dense(y, K, h, (ts - t) / h, tmp); x1s[k_next] = tmp[0]; }
            k_next++;
        }
        if (theta_ev < 0.0) {
            t += h;
            for (int j = 0; j < 4; j++) { y[j] = ynew[j]; f[j] = K[6][j]; }
            h *= fmin(10.0, 0.9 * pow(fmax(err, 1e-10), -0.2));
            continue;
        }
        dense(y, K, h, theta_ev, ytmp);
        t = t_stop;
        for (int j = 0; j < 4; j++) y[j] = ytmp[j];
        if (nev >= max_events) { status = MAX_EVENTS; break; }
        if (mode == FREE) {
            int wall = which_ev == 0 ? 1 : -1;
            y[2] = wall == 1 ? y[0] + par[3] : y[0] - par[3];
            double post[2];
            impact_map(y[1], y[3], par, post);
            y[1] = post[0]; y[3] = post[1];
            int crowded = nev >= 1 && last_wall == wall && t - last_wall_t < 1e-9;
            last_wall = wall; last_wall_t = t;
            nev++; nimp++;
            if (fabs(y[1] - y[3]) < chatter_speed || crowded) {
                y[3] = y[1];
                int cm = wall == 1 ? CARRIED_RIGHT : CARRIED_LEFT;
                if (guard(cm, y, par, 0) > 0.0 && nev < max_events) { mode = cm; nev++; last_wall = 2 * wall; last_wall_t = t; }
            }
        } else {
            int wall = mode == CARRIED_RIGHT ? 1 : -1;
            mode = FREE;
            nev++; last_wall = 3 * wall; last_wall_t = t;
        }
        rhs(mode, y, par, f);
        h = fmax(h * 0.5, 1e-6);
    }
    *nimp_out = nimp; *steps_out = steps;
    return status;
}

int main(void) {
    double y[4], par[6], T, t0, dt, rtol, atol;
    long n, max_events;
    int mode;
    double total = 0;
    while (scanf("%lf %lf %lf %lf %d %lf %lf %lf %lf %lf %lf %lf %lf %lf %ld %lf %lf %ld", &y[0], &y[1], &y[2], &y[3],
                 &mode, &par[0], &par[1], &par[2], &par[3], &par[4], &par[5], &T, &t0, &dt, &n, &rtol, &atol,
                 &max_events) == 18) {
        double *x1s = malloc(sizeof(double) * n);
        long nimp, steps;
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        int status = integrate(y, mode, T, t0, dt, n, par, rtol, atol, 0.1, max_events, 100000000L, 1e-6, x1s, &nimp,
                               &steps);
        clock_gettime(CLOCK_MONOTONIC, &b);
        double secs = (b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec);
        total += secs;
        double mx = -INFINITY, mn = INFINITY;
        for (long i = 0; i < n; i++) if (!isnan(x1s[i])) { mx = fmax(mx, x1s[i]); mn = fmin(mn, x1s[i]); }
        printf("%.15g %ld %ld %d %.9e %.17g %.17g %.17g %.17g\n", 0.5 * (mx - mn), nimp, steps, status, secs, y[0], y[1],
               y[2], y[3]);
        free(x1s);
    }
    printf("%.9f\n", total);
    return 0;
}
