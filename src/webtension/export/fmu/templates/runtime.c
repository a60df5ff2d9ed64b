/* The sampled-data loop of webtension.sim.loop.run_kernel for one line, in C.
 *
 * The physics (the kernels run_kernel's Runge-Kutta stages call, and what they call) and
 * the controller's step above were translated from their Python source by
 * webtension.export.fmu.ctranslate; this part
 * is the template webtension.export.fmu.model_c fills in: the zero-order-hold controller
 * sample, the line-speed input (the speed profile of `webtension simulate`), the classical
 * Runge-Kutta stages and the divergence checks, in the order run_kernel has them. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <stdio.h>
#include "model.h"

#define WT_ARR1(p, n) ((wt_f1){(p), (n)})
#define WT_IARR2(p, a, b) ((wt_i2){(p), (a), (b)})
#define WT_FARR2(p, a, b) ((wt_f2){(p), (a), (b)})

enum { K_TIME, K_AUX, K_X, K_MEAS, K_CMD, K_FLAGS, K_SLACK, K_STOP, K_DIVERGED,
       K_IN_SPEED, K_IN_REF, K_IN_NOISE, K_IN_U,
       K_P_PE, K_P_PSP, K_P_G, K_P_PLC, K_P_CP, K_P_SWITCH, K_P_MAXT };
typedef struct { int kind; int64_t i; int64_t inv; int tunable; } wt_var;

@DATA@

struct wt_model {
    double x[WT_NX_], u[WT_NU_], cs[WT_NCS_], cp[WT_NCP_], sig[WT_NSIG];
    int64_t ie[WT_NEL * WT_NIE], isp[WT_NSP * WT_NIS], ilc[WT_NLC_ * WT_NILC];
    double pe[WT_NEL * WT_NPE], psp[WT_NSP * WT_NPS], plc[WT_NLC_ * WT_NPLC], g[WT_NG];
    double in_speed, in_ref, in_noise, in_u[WT_NU_];
    double switch_on, max_tension, t0, held;
    int64_t step;
    int status;
    int64_t fail_step, fail_index;
    double kk[WT_NX_], acc[WT_NX_], xt[WT_NX_], aux[WT_NAUX], aux_t[WT_NAUX], work[WT_NWORK];
    double v_before[2 * WT_NEL], o_before[2 * WT_NEL];
    double o_aux[WT_NAUX], o_u[WT_NU_], o_cs[WT_NCS_], o_sig[WT_NSIG], o_kk[WT_NX_];
    int valid;
};

@CODE@

/* the stage calls of run_kernel (generated): t the step's time, ts the stage's */
static void wt_rhs(wt_model *m, double t, double ts, double *x, double *u, double *dx,
                   double *aux) {
    wt_stage_rhs(m, t, ts, x, u, dx, aux);
}

static double wt_time_of(const wt_model *m, int64_t step) { return m->t0 + step * WT_DT; }

/* The controller sample of `step` (when it is one) into u, cs and sig, then the inputs
 * (line speed, trims, commands) into u: as run_kernel does at the start of a step. */
static int wt_sample(wt_model *m, int64_t step, double *u, double *cs, double *sig,
                     double *held) {
    double t = wt_time_of(m, step);
    int64_t e;
    if (step % WT_CTRL_EVERY == 0) {
        double meas = NAN, command;
        if (WT_SENSOR >= 0) {
            double res = m->plc[WT_SENSOR_LC * WT_NPLC + WT_PLC_RES];
            meas = m->x[WT_SENSOR] + m->in_noise;
            if (res > 0.0) meas = res * floor(meas / res + 0.5);
        }
        sig[WT_SIG_MEASUREMENT] = meas;
        sig[WT_SIG_REFERENCE] = m->in_ref;
        sig[WT_SIG_FEEDFORWARD] = 0.0;
        sig[WT_SIG_TIME] = t;
        sig[WT_SIG_ENABLED] = step >= (int64_t)ceil(m->switch_on / WT_DT - 1e-9) ? 1.0 : 0.0;
        if (WT_POSITION >= 0) sig[WT_SIG_DANCER_POSITION] = m->x[WT_POSITION];
        if (WT_MASTER >= 0)
            sig[WT_SIG_LINE_SPEED] = m->x[m->ie[WT_MASTER * WT_NIE + WT_IE_OMEGA]]
                                     * m->pe[WT_MASTER * WT_NPE + WT_PE_R];
        command = wt_controller(m, cs, sig);
        if (!isfinite(command)) return 1;
        if (WT_COMMAND >= 0) { u[WT_COMMAND] = command; *held = command; }
    }
    for (e = 0; e < WT_NU; e++)
        if (e != WT_COMMAND) u[e] = m->in_u[e];
    {
        double ratio = m->in_speed / WT_LINE_SPEED;
        for (e = 0; e < WT_NEL; e++) {
            int64_t k = m->ie[e * WT_NIE + WT_IE_DRIVE_INPUT];
            if (m->ie[e * WT_NIE + WT_IE_DRIVE] == WT_DRIVE_SPEED && k >= 0) {
                u[k] = m->pe[e * WT_NPE + WT_PE_VREF] * (ratio - 1.0)
                       + (WT_COMMAND == k ? *held : 0.0);
                if (k != WT_COMMAND) u[k] += m->in_u[k];
            }
        }
    }
    return 0;
}

static int wt_fail(wt_model *m, int code, int64_t step, int64_t index) {
    m->status = code; m->fail_step = step; m->fail_index = index; m->valid = 0;
    return code;
}

int wt_do_steps(wt_model *m, int64_t n) {
    int64_t j, i, stage;
    const double dt = WT_DT;
    if (m->status) return m->status;
    for (j = 0; j < n; j++) {
        int64_t step = m->step;
        double t = wt_time_of(m, step), acc = 0.0;
        if (wt_sample(m, step, m->u, m->cs, m->sig, &m->held))
            return wt_fail(m, WT_ST_BAD_COMMAND, step, WT_COMMAND);
        /* the friction's mode, held through the step (sim/friction.py) */
        if (m->g[WT_G_STICK] > 0.5) wt_stick_start(m, m->v_before);
        for (stage = 0; stage < 4; stage++) {
            for (i = 0; i < WT_NX; i++)
                m->xt[i] = stage == 0 ? m->x[i] : stage < 3 ? m->x[i] + 0.5 * dt * m->kk[i]
                                                            : m->x[i] + dt * m->kk[i];
            double ts = stage == 0 ? t : stage < 3 ? t + 0.5 * dt : t + dt;
            wt_rhs(m, t, ts, m->xt, m->u, m->kk, stage == 0 ? m->aux : m->aux_t);
            for (i = 0; i < WT_NX; i++)
                m->acc[i] = stage == 0 ? m->kk[i] : stage < 3 ? m->acc[i] + 2.0 * m->kk[i]
                                                              : m->acc[i] + m->kk[i];
        }
        for (i = 0; i < WT_NX; i++) acc += m->x[i] * 0.0;
        if (acc != 0.0 || isnan(acc))
            for (i = 0; i < WT_NX; i++)
                if (!isfinite(m->x[i])) return wt_fail(m, WT_ST_NAN, step, i);
        for (i = 0; i < WT_NSP; i++)
            if (m->aux[i] > m->max_tension) return wt_fail(m, WT_ST_RUNAWAY, step, i);
        for (i = 0; i < WT_NX; i++) m->x[i] += dt / 6.0 * m->acc[i];
        /* a velocity under stick-slip friction that reached zero comes to rest exactly */
        if (m->g[WT_G_STICK] > 0.5) wt_stick_capture(m, m->v_before);
        m->step = step + 1;
    }
    for (i = 0; i < WT_NX; i++)  /* a state that is no number fails this step, not the next */
        if (!isfinite(m->x[i])) return wt_fail(m, WT_ST_NAN, m->step, i);
    m->valid = 0;
    return 0;
}

/* Outputs at the current step: the record run_kernel writes for it (sample included). */
static void wt_outputs(wt_model *m) {
    double held = m->held;
    if (m->valid) return;
    memcpy(m->o_u, m->u, sizeof m->o_u);
    memcpy(m->o_cs, m->cs, sizeof m->o_cs);
    memcpy(m->o_sig, m->sig, sizeof m->o_sig);
    (void)wt_sample(m, m->step, m->o_u, m->o_cs, m->o_sig, &held);
    if (m->g[WT_G_STICK] > 0.5) wt_stick_start(m, m->o_before);
    wt_rhs(m, wt_time_of(m, m->step), wt_time_of(m, m->step), m->x, m->o_u, m->o_kk,
           m->o_aux);
    m->valid = 1;
}

void wt_reset(wt_model *m) {
    memset(m, 0, sizeof *m);
    memcpy(m->x, WT_X0, sizeof m->x); memcpy(m->u, WT_U0, sizeof m->u);
    memcpy(m->cs, WT_CS0, sizeof m->cs); memcpy(m->cp, WT_CP0, sizeof m->cp);
    memcpy(m->ie, WT_IE0, sizeof m->ie); memcpy(m->isp, WT_ISP0, sizeof m->isp);
    memcpy(m->ilc, WT_ILC0, sizeof m->ilc); memcpy(m->pe, WT_PE0, sizeof m->pe);
    memcpy(m->psp, WT_PSP0, sizeof m->psp); memcpy(m->plc, WT_PLC0, sizeof m->plc);
    memcpy(m->g, WT_G0, sizeof m->g); memcpy(m->in_u, WT_U0, sizeof m->in_u);
    m->in_speed = WT_LINE_SPEED; m->in_ref = WT_REFERENCE; m->max_tension = WT_MAX_TENSION;
    m->held = WT_COMMAND >= 0 ? WT_U0[WT_COMMAND >= 0 ? WT_COMMAND : 0] : 0.0;
}

wt_model *wt_new(void) {
    wt_model *m = (wt_model *)calloc(1, sizeof(wt_model));
    if (m) wt_reset(m);
    return m;
}

void wt_free(wt_model *m) { free(m); }

void wt_set_start(wt_model *m, double t0) { m->t0 = t0; m->valid = 0; }

double wt_now(const wt_model *m) { return wt_time_of(m, m->step); }

int wt_status(const wt_model *m, char *text, size_t size) {
    static const char *what[] = {"", "state %s is not finite", "tension of %s above the "
                                 "runaway limit (line.max_tension_N)",
                                 "the controller's command is not finite (%s)"};
    char buf[160];
    if (!m->status) { if (size) text[0] = 0; return 0; }
    snprintf(buf, sizeof buf, what[m->status],
             m->status == WT_ST_NAN ? WT_STATE_NAMES[m->fail_index]
             : m->status == WT_ST_RUNAWAY ? WT_SPAN_NAMES[m->fail_index] : "command");
    snprintf(text, size, "diverged at t = %.6g s: %s", wt_time_of(m, m->fail_step), buf);
    return m->status;
}

/* 0: done; 1: unknown reference; 2: a fixed parameter after initialization; 3: an output */
int wt_set(wt_model *m, unsigned vr, double v, int initializing) {
    const wt_var *d;
    if (vr >= WT_NVARS) return 1;
    d = &WT_VARS[vr];
    if (d->kind >= K_P_PE && !d->tunable && !initializing) return 2;
    switch (d->kind) {
    case K_IN_SPEED: m->in_speed = v; break;
    case K_IN_REF: m->in_ref = v; break;
    case K_IN_NOISE: m->in_noise = v; break;
    case K_IN_U: m->in_u[d->i] = v; break;
    case K_P_PE: m->pe[d->i] = v; if (d->inv >= 0) m->pe[d->inv] = 1.0 / v; break;
    case K_P_PSP: m->psp[d->i] = v; if (d->inv >= 0) m->psp[d->inv] = 1.0 / v; break;
    case K_P_G: m->g[d->i] = v; if (d->inv >= 0) m->g[d->inv] = 1.0 / v; break;
    case K_P_PLC: m->plc[d->i] = v; break;
    case K_P_CP: m->cp[d->i] = v; break;
    case K_P_SWITCH: m->switch_on = v; break;
    case K_P_MAXT: m->max_tension = v; break;
    default: return 3;
    }
    m->valid = 0;
    return 0;
}

int wt_get(wt_model *m, unsigned vr, double *v) {
    const wt_var *d;
    if (vr >= WT_NVARS) return 1;
    d = &WT_VARS[vr];
    if (d->kind >= K_AUX && d->kind <= K_FLAGS && !m->status) wt_outputs(m);
    switch (d->kind) {
    case K_TIME: *v = wt_now(m); break;
    case K_AUX: *v = m->status ? NAN : m->o_aux[d->i]; break;
    case K_X: *v = m->x[d->i]; break;
    case K_MEAS: *v = m->status ? NAN : m->o_sig[WT_SIG_MEASUREMENT]; break;
    case K_CMD: *v = m->status ? NAN : (WT_COMMAND >= 0 ? m->o_u[WT_COMMAND] : 0.0); break;
    case K_FLAGS: *v = m->status ? NAN : m->o_cs[0]; break;
    case K_SLACK: *v = m->x[d->i] <= 0.0 ? 1.0 : 0.0; break;
    case K_STOP: {
        int64_t kx = m->ie[d->i * WT_NIE + WT_IE_X];
        double pos = m->x[kx];
        *v = pos > m->pe[d->i * WT_NPE + WT_PE_XMAX] ? 1.0
             : pos < m->pe[d->i * WT_NPE + WT_PE_XMIN] ? -1.0 : 0.0;
        break;
    }
    case K_DIVERGED: *v = m->status ? 1.0 : 0.0; break;
    case K_IN_SPEED: *v = m->in_speed; break;
    case K_IN_REF: *v = m->in_ref; break;
    case K_IN_NOISE: *v = m->in_noise; break;
    case K_IN_U: *v = m->in_u[d->i]; break;
    case K_P_PE: *v = m->pe[d->i]; break;
    case K_P_PSP: *v = m->psp[d->i]; break;
    case K_P_G: *v = m->g[d->i]; break;
    case K_P_PLC: *v = m->plc[d->i]; break;
    case K_P_CP: *v = m->cp[d->i]; break;
    case K_P_SWITCH: *v = m->switch_on; break;
    case K_P_MAXT: *v = m->max_tension; break;
    default: return 1;
    }
    return 0;
}
