/* The line model behind the FMI functions (webtension.export.fmu): one instance per FMU
 * instance, stepped with the plant step WT_STEP_SIZE. */
#ifndef WT_MODEL_H
#define WT_MODEL_H
#include <stddef.h>
#include <stdint.h>

typedef struct wt_model wt_model;

wt_model *wt_new(void);
void wt_free(wt_model *m);
void wt_reset(wt_model *m);
void wt_set_start(wt_model *m, double t0);
double wt_now(const wt_model *m);
int wt_do_steps(wt_model *m, int64_t n);
int wt_status(const wt_model *m, char *text, size_t size);
int wt_set(wt_model *m, unsigned vr, double v, int initializing);
int wt_get(wt_model *m, unsigned vr, double *v);

extern const double WT_STEP_SIZE;
extern const char WT_TOKEN[];
#endif
