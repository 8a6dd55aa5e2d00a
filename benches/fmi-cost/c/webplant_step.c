/* A plain C implementation of WebPlant's step over one communication interval: the reference
 * the FMU's set + doStep + get is compared with (docs/performance.md).
 *
 * The same equations as the Rust plant (docs/model.md §1, src/plant/): web span (3) with the
 * slack-web rule, rolls (1), (2) with radii (29), (30) and wound inertia, Karnopp stick-slip
 * friction with the friction sign frozen over a sub-step and the stick rule after it, the
 * unwind eccentricity torque, the tension clipped at 0; classical RK4 in `nsub` equal
 * sub-steps. No load-cell lag and no noise (both off at the operating point measured). No
 * checks of any kind: it is the cost of the arithmetic alone, the floor an FMU can approach.
 */
#include <math.h>

struct wp_params {
    double L, K, R_u0, R_r0, R_core, h, J_fix_u, J_fix_r, wound, b_u, b_r, C_u, C_r, C_su, C_sr, K_u, K_r, W_u,
        e_u, phi_u, omega_eps;
};

/* tension, omega_u, omega_r, theta_u, theta_r */
struct wp_state {
    double x[5];
};

/* what a master reads after the step: speeds, angles, tension, surface speeds, radii */
struct wp_outputs {
    double omega_u, omega_r, theta_u, theta_r, tension, v_u, v_r, R_u, R_r;
};

#define TWO_PI 6.283185307179586

static int stuck(double t_ext, double c_s) { return fabs(t_ext) <= c_s * (1.0 + 1e-12) + 1e-15; }

static double sgn(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }

static double pow4(double x) {
    double x2 = x * x;
    return x2 * x2;
}

/* frozen: 0 = Karnopp rule at this state, else the frozen sign */
static double accel(double j, double w, double t_ext, double b, double c, double c_s, double eps, double frozen) {
    double s = frozen;
    if (s == 0.0) {
        if (fabs(w) < eps) {
            if (stuck(t_ext, c_s)) return 0.0;
            s = sgn(t_ext);
        } else {
            s = sgn(w);
        }
    }
    return (t_ext - b * w - c * s) / j;
}

static void rhs(const struct wp_params *p, const double *x, double u_u, double u_r, double fu, double fr, double *dx) {
    double t = x[0] > 0.0 ? x[0] : 0.0;
    double R_u = p->R_u0 - p->h * x[3] / TWO_PI;
    double R_r = p->R_r0 + p->h * x[4] / TWO_PI;
    if (R_r < p->R_core) R_r = p->R_core;
    double tu = R_u * t - p->K_u * u_u;
    double we = p->W_u * p->e_u;
    if (we != 0.0) tu -= we * sin(x[3] + p->phi_u);
    double tr = p->K_r * u_r - R_r * t;
    double J_u = p->J_fix_u + p->wound * (pow4(R_u) - pow4(p->R_core));
    double J_r = p->J_fix_r + p->wound * (pow4(R_r) - pow4(p->R_core));
    double d = p->K * (R_r * x[2] - R_u * x[1]) - t * R_r * x[2] / p->L;
    dx[0] = (t <= 0.0 && d < 0.0) ? 0.0 : d;
    dx[1] = accel(J_u, x[1], tu, p->b_u, p->C_u, p->C_su, p->omega_eps, fu);
    dx[2] = accel(J_r, x[2], tr, p->b_r, p->C_r, p->C_sr, p->omega_eps, fr);
    dx[3] = x[1];
    dx[4] = x[2];
}

static double after(double w, double frozen, double t_ext, double c_s, double eps) {
    if (frozen != 0.0 && w * frozen <= 0.0) return 0.0;
    if (fabs(w) < eps && stuck(t_ext, c_s)) return 0.0;
    return w;
}

/* Advances `s` by `h` with the voltages held, in `nsub` RK4 sub-steps, and writes the outputs. */
void webplant_c_step(const struct wp_params *p, struct wp_state *s, double u_u, double u_r, double h, int nsub,
                     struct wp_outputs *o) {
    double dt = h / nsub;
    double *x = s->x;
    for (int n = 0; n < nsub; n++) {
        double fu = fabs(x[1]) >= p->omega_eps ? sgn(x[1]) : 0.0;
        double fr = fabs(x[2]) >= p->omega_eps ? sgn(x[2]) : 0.0;
        double k1[5], k2[5], k3[5], k4[5], y[5];
        rhs(p, x, u_u, u_r, fu, fr, k1);
        for (int i = 0; i < 5; i++) y[i] = x[i] + 0.5 * dt * k1[i];
        rhs(p, y, u_u, u_r, fu, fr, k2);
        for (int i = 0; i < 5; i++) y[i] = x[i] + 0.5 * dt * k2[i];
        rhs(p, y, u_u, u_r, fu, fr, k3);
        for (int i = 0; i < 5; i++) y[i] = x[i] + dt * k3[i];
        rhs(p, y, u_u, u_r, fu, fr, k4);
        for (int i = 0; i < 5; i++) x[i] += dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        if (x[0] < 0.0) x[0] = 0.0;
        double t = x[0];
        double R_u = p->R_u0 - p->h * x[3] / TWO_PI;
        double R_r = p->R_r0 + p->h * x[4] / TWO_PI;
        if (R_r < p->R_core) R_r = p->R_core;
        double tu = R_u * t - p->K_u * u_u;
        double we = p->W_u * p->e_u;
        if (we != 0.0) tu -= we * sin(x[3] + p->phi_u);
        double tr = p->K_r * u_r - R_r * t;
        x[1] = after(x[1], fu, tu, p->C_su, p->omega_eps);
        x[2] = after(x[2], fr, tr, p->C_sr, p->omega_eps);
    }
    double R_u = p->R_u0 - p->h * x[3] / TWO_PI;
    double R_r = p->R_r0 + p->h * x[4] / TWO_PI;
    if (R_r < p->R_core) R_r = p->R_core;
    o->omega_u = x[1];
    o->omega_r = x[2];
    o->theta_u = x[3];
    o->theta_r = x[4];
    o->tension = x[0];
    o->v_u = R_u * x[1];
    o->v_r = R_r * x[2];
    o->R_u = R_u;
    o->R_r = R_r;
}
