/* The CPython extension atdrive._atdrive: the library's scenarios, runs, batches, cycles, the
 * converter map and the fixed-step handle, written against the CPython and NumPy C APIs.
 * The Python package atdrive (python/atdrive/__init__.py) wraps it in the documented API
 * (docs/python.md); this module stays close to the C functions.
 *
 * Rows. A run's rows go into one growing buffer of doubles, ny outputs and the row kind per
 * row; at the end the buffer is trimmed and handed to a NumPy structured array as its data,
 * owned by the array through a capsule base: the rows are never copied.
 *
 * The GIL is released around every run, batch and cycle run; nothing of Python is touched
 * while it is released (names and values are copied to C before).
 *
 * Interrupts. A run on the interpreter's main thread installs a SIGINT handler of its own for
 * the duration of the run that sets the flag the library's solvers check between steps
 * (atd_solver_opts.cancel): Ctrl-C stops the run at the next step with ATD_ERR_INTERRUPTED,
 * the previous handler is restored, and the package raises atdrive.Interrupted (a
 * KeyboardInterrupt). The flag is the one piece of process-wide state: a signal handler gets
 * no argument. Runs on other threads are not cancelled by Ctrl-C. */
#define PY_SSIZE_T_CLEAN
#define _POSIX_C_SOURCE 200809L
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "atdrive/atdrive.h"
#include "converter_map.h"

/* ---- interrupts -------------------------------------------------------------------------- */

static volatile sig_atomic_t interrupt_flag;
static unsigned long main_thread_ident;

static void on_sigint(int sig)
{
    (void)sig;
    interrupt_flag = 1;
}

typedef struct sigint_guard {
    int installed;
    struct sigaction old;
    volatile sig_atomic_t local; /* the flag of a run off the main thread (never set) */
} sigint_guard;

/* The cancel flag for a run: on the main thread the SIGINT flag, with the handler installed
 * (unless SIGINT is ignored); elsewhere a flag nobody sets. Called with the GIL held. */
static const volatile sig_atomic_t *sigint_begin(sigint_guard *g)
{
    g->installed = 0;
    g->local = 0;
    if (PyThread_get_thread_ident() != main_thread_ident) {
        return &g->local;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_sigint;
    sigemptyset(&sa.sa_mask);
    if (sigaction(SIGINT, NULL, &g->old) != 0 || g->old.sa_handler == SIG_IGN) {
        return &g->local;
    }
    interrupt_flag = 0;
    if (sigaction(SIGINT, &sa, NULL) == 0) {
        g->installed = 1;
        return &interrupt_flag;
    }
    return &g->local;
}

/* Restores the handler; 1 when Ctrl-C arrived during the run. */
static int sigint_end(sigint_guard *g)
{
    if (!g->installed) {
        return 0;
    }
    (void)sigaction(SIGINT, &g->old, NULL);
    int hit = interrupt_flag != 0;
    interrupt_flag = 0;
    return hit;
}

/* A Ctrl-C that came too late to stop the run (it had finished): the interpreter's
 * KeyboardInterrupt at its next check, as if the handler had been its own. */
static void forward_late_interrupt(int hit, int rc)
{
    if (hit && rc != ATD_ERR_INTERRUPTED) {
        PyErr_SetInterrupt();
    }
}

/* ---- rows -------------------------------------------------------------------------------- */

typedef struct rowbuf {
    atd_ctx *ctx;
    double *buf;
    size_t n, cap, ny, width; /* width = ny + 1 (the row kind) */
} rowbuf;

static void rowbuf_init(rowbuf *b, atd_ctx *ctx, size_t ny, size_t expect)
{
    b->ctx = ctx;
    b->buf = NULL;
    b->n = 0;
    b->cap = expect;
    b->ny = ny;
    b->width = ny + 1;
}

static int on_row(void *user, double t, const double *y, size_t ny, atd_row_kind kind)
{
    (void)t;
    rowbuf *b = user;
    if (ny != b->ny) {
        return atd_ctx_error(b->ctx, ATD_ERR_INVALID, "row of %zu outputs, %zu expected", ny,
                             b->ny);
    }
    if (b->buf == NULL || b->n == b->cap) {
        size_t cap = b->buf == NULL ? (b->cap > 16 ? b->cap : 16) : b->cap * 2;
        double *nb = realloc(b->buf, cap * b->width * sizeof *nb);
        if (nb == NULL) {
            return atd_ctx_error(b->ctx, ATD_ERR_NOMEM, "out of memory for %zu rows", cap);
        }
        b->buf = nb;
        b->cap = cap;
    }
    double *r = b->buf + b->n * b->width;
    memcpy(r, y, ny * sizeof *y);
    r[ny] = (double)kind;
    b->n++;
    return ATD_OK;
}

static void free_capsule(PyObject *cap)
{
    free(PyCapsule_GetPointer(cap, "atdrive.rows"));
}

/* The dtype of a row: every output as float64 under its name, then event_kind. */
static PyArray_Descr *row_descr(const atd_var *vars, size_t ny)
{
    PyObject *list = PyList_New((Py_ssize_t)ny + 1);
    if (list == NULL) {
        return NULL;
    }
    for (size_t i = 0; i <= ny; i++) {
        const char *name = i == ny ? "event_kind" : vars[i].name;
        PyObject *item = Py_BuildValue("(ss)", name, "<f8");
        if (item == NULL) {
            Py_DECREF(list);
            return NULL;
        }
        PyList_SET_ITEM(list, (Py_ssize_t)i, item);
    }
    PyArray_Descr *d = NULL;
    int ok = PyArray_DescrConverter(list, &d);
    Py_DECREF(list);
    return ok ? d : NULL;
}

/* A structured array over data (n rows of the dtype d, which it steals; cap rows allocated),
 * owning data: it is freed with the array. A buffer more than twice its rows is trimmed
 * first (a trim may move the rows, when the allocator cannot shrink in place). With copy,
 * data is copied and stays the caller's. */
static PyObject *array_over_cap(PyArray_Descr *d, double *data, size_t n, size_t cap,
                                size_t width, int copy)
{
    if (d == NULL) {
        if (!copy) {
            free(data);
        }
        return NULL;
    }
    size_t bytes = n * width * sizeof(double);
    double *mine = data;
    if (copy || mine == NULL) {
        mine = malloc(bytes > 0 ? bytes : 1);
        if (mine == NULL) {
            Py_DECREF(d);
            return PyErr_NoMemory();
        }
        if (bytes > 0 && data != NULL) {
            memcpy(mine, data, bytes);
        }
    } else if (cap > 2 * n + 1024) {
        double *shrunk = realloc(mine, bytes > 0 ? bytes : 1);
        if (shrunk != NULL) {
            mine = shrunk;
        }
    }
    PyObject *owner = PyCapsule_New(mine, "atdrive.rows", free_capsule);
    if (owner == NULL) {
        free(mine);
        Py_DECREF(d);
        return NULL;
    }
    npy_intp dims[1] = {(npy_intp)n};
    PyObject *arr = PyArray_NewFromDescr(&PyArray_Type, d, 1, dims, NULL, mine,
                                         NPY_ARRAY_CARRAY, NULL);
    if (arr == NULL) {
        Py_DECREF(owner);
        return NULL;
    }
    if (PyArray_SetBaseObject((PyArrayObject *)arr, owner) != 0) {
        Py_DECREF(arr);
        return NULL;
    }
    return arr;
}

static PyObject *array_over(PyArray_Descr *d, double *data, size_t n, size_t width, int copy)
{
    return array_over_cap(d, data, n, n, width, copy);
}

/* The rows of a run as an array that takes over rb's buffer. */
static PyObject *rows_array(PyArray_Descr *d, rowbuf *rb)
{
    return array_over_cap(d, rb->buf, rb->n, rb->buf ? rb->cap : 0, rb->width, 0);
}

/* ---- errors ------------------------------------------------------------------------------ */

/* (status, message) of the ctx: the package turns it into an atdrive.Error. */
static PyObject *status_tuple(const atd_ctx *ctx, int rc)
{
    const char *msg = atd_ctx_message(ctx);
    return Py_BuildValue("(iN)", rc,
                         PyUnicode_DecodeUTF8(msg, (Py_ssize_t)strlen(msg), "replace"));
}

static PyObject *LibError; /* _atdrive.LibError(status, message): the package maps it */

static PyObject *raise_ctx(const atd_ctx *ctx, int rc)
{
    PyObject *t = status_tuple(ctx, rc);
    if (t != NULL) {
        PyErr_SetObject(LibError, t);
        Py_DECREF(t);
    }
    return NULL;
}

/* ---- Scenario ---------------------------------------------------------------------------- */

typedef struct ScenarioObject {
    PyObject_HEAD
    atd_scenario *s;
} ScenarioObject;

static PyTypeObject ScenarioType;

static PyObject *scenario_wrap(PyTypeObject *type, atd_scenario *s)
{
    ScenarioObject *o = (ScenarioObject *)type->tp_alloc(type, 0);
    if (o == NULL) {
        atd_scenario_destroy(s);
        return NULL;
    }
    o->s = s;
    return (PyObject *)o;
}

static int kind_of(const char *kind, atd_scenario_kind *out)
{
    if (strcmp(kind, "rig") == 0) {
        *out = ATD_SCENARIO_RIG;
    } else if (strcmp(kind, "driveline") == 0) {
        *out = ATD_SCENARIO_DRIVELINE;
    } else {
        PyErr_Format(PyExc_ValueError, "kind '%s': allowed 'rig' or 'driveline'", kind);
        return -1;
    }
    return 0;
}

static PyObject *Scenario_new(PyTypeObject *type, PyObject *args, PyObject *kw)
{
    static char *kwlist[] = {"kind", NULL};
    const char *kind = "driveline";
    if (!PyArg_ParseTupleAndKeywords(args, kw, "|s", kwlist, &kind)) {
        return NULL;
    }
    atd_scenario_kind k;
    if (kind_of(kind, &k) != 0) {
        return NULL;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return PyErr_NoMemory();
    }
    atd_scenario *s = atd_scenario_create(ctx, k);
    PyObject *r = s ? scenario_wrap(type, s) : raise_ctx(ctx, atd_ctx_status(ctx));
    atd_ctx_destroy(ctx);
    return r;
}

static void Scenario_dealloc(ScenarioObject *o)
{
    atd_scenario_destroy(o->s);
    Py_TYPE(o)->tp_free((PyObject *)o);
}

static PyObject *Scenario_load(PyObject *cls, PyObject *args)
{
    PyObject *pathobj = NULL;
    if (!PyArg_ParseTuple(args, "O&", PyUnicode_FSConverter, &pathobj)) {
        return NULL;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        Py_DECREF(pathobj);
        return PyErr_NoMemory();
    }
    const char *path = PyBytes_AS_STRING(pathobj);
    atd_scenario *s;
    Py_BEGIN_ALLOW_THREADS
    s = atd_scenario_load(ctx, path);
    Py_END_ALLOW_THREADS
    PyObject *r = s ? scenario_wrap((PyTypeObject *)cls, s) : raise_ctx(ctx, atd_ctx_status(ctx));
    atd_ctx_destroy(ctx);
    Py_DECREF(pathobj);
    return r;
}

static PyObject *Scenario_from_text(PyObject *cls, PyObject *args)
{
    const char *name, *text;
    Py_ssize_t len;
    if (!PyArg_ParseTuple(args, "ss#", &name, &text, &len)) {
        return NULL;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return PyErr_NoMemory();
    }
    atd_scenario *s;
    Py_BEGIN_ALLOW_THREADS
    s = atd_scenario_load_text(ctx, name, text, (size_t)len);
    Py_END_ALLOW_THREADS
    PyObject *r = s ? scenario_wrap((PyTypeObject *)cls, s) : raise_ctx(ctx, atd_ctx_status(ctx));
    atd_ctx_destroy(ctx);
    return r;
}

static PyObject *Scenario_copy(ScenarioObject *o, PyObject *unused)
{
    (void)unused;
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return PyErr_NoMemory();
    }
    atd_scenario *s = atd_scenario_copy(ctx, o->s);
    PyObject *r = s ? scenario_wrap(Py_TYPE(o), s) : raise_ctx(ctx, atd_ctx_status(ctx));
    atd_ctx_destroy(ctx);
    return r;
}

static PyObject *Scenario_get(ScenarioObject *o, PyObject *args)
{
    const char *name;
    if (!PyArg_ParseTuple(args, "s", &name)) {
        return NULL;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return PyErr_NoMemory();
    }
    double v = 0.0;
    int rc = atd_scenario_get_param(ctx, o->s, name, &v);
    PyObject *r = rc == ATD_OK ? PyFloat_FromDouble(v) : raise_ctx(ctx, rc);
    atd_ctx_destroy(ctx);
    return r;
}

static PyObject *Scenario_set(ScenarioObject *o, PyObject *args)
{
    const char *name;
    double v;
    if (!PyArg_ParseTuple(args, "sd", &name, &v)) {
        return NULL;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return PyErr_NoMemory();
    }
    int rc = atd_scenario_set_param(ctx, o->s, name, v);
    PyObject *r = rc == ATD_OK ? Py_NewRef(Py_None) : raise_ctx(ctx, rc);
    atd_ctx_destroy(ctx);
    return r;
}

static PyObject *Scenario_load_params(ScenarioObject *o, PyObject *args)
{
    PyObject *pathobj = NULL;
    if (!PyArg_ParseTuple(args, "O&", PyUnicode_FSConverter, &pathobj)) {
        return NULL;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        Py_DECREF(pathobj);
        return PyErr_NoMemory();
    }
    int rc = atd_params_load_all(ctx, PyBytes_AS_STRING(pathobj), o->s);
    PyObject *r = rc == ATD_OK ? Py_NewRef(Py_None) : raise_ctx(ctx, rc);
    atd_ctx_destroy(ctx);
    Py_DECREF(pathobj);
    return r;
}

static PyObject *Scenario_validate(ScenarioObject *o, PyObject *unused)
{
    (void)unused;
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return PyErr_NoMemory();
    }
    int rc = atd_scenario_validate(ctx, o->s);
    PyObject *r = rc == ATD_OK ? Py_NewRef(Py_None) : raise_ctx(ctx, rc);
    atd_ctx_destroy(ctx);
    return r;
}

/* [(name, unit, description)] of the outputs of the assembly the scenario builds. */
static PyObject *var_list(const atd_var *v, size_t n)
{
    PyObject *l = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; l != NULL && i < n; i++) {
        PyObject *t = Py_BuildValue("(sss)", v[i].name, v[i].unit, v[i].description);
        if (t == NULL) {
            Py_CLEAR(l);
            break;
        }
        PyList_SET_ITEM(l, (Py_ssize_t)i, t);
    }
    return l;
}

static PyObject *Scenario_outputs(ScenarioObject *o, PyObject *unused)
{
    (void)unused;
    size_t ny = 0;
    const atd_var *v = atd_scenario_outputs_of(o->s, &ny);
    return var_list(v, ny);
}

/* [(name, unit, description, min, max, value)] of every parameter of the assembly. */
static PyObject *Scenario_parameters(ScenarioObject *o, PyObject *unused)
{
    (void)unused;
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return PyErr_NoMemory();
    }
    atd_assembly *a = atd_assembly_create(ctx, o->s);
    if (a == NULL) {
        PyObject *r = raise_ctx(ctx, atd_ctx_status(ctx));
        atd_ctx_destroy(ctx);
        return r;
    }
    size_t n = atd_assembly_param_count(a);
    PyObject *l = PyList_New((Py_ssize_t)n);
    for (size_t i = 0; l != NULL && i < n; i++) {
        atd_param_info info;
        double v = 0.0;
        (void)atd_assembly_param_info(a, i, &info);
        (void)atd_assembly_get_param_at(a, i, &v);
        PyObject *t = Py_BuildValue("(sssddd)", info.name, info.unit,
                                    info.description ? info.description : "", info.min,
                                    info.max, v);
        if (t == NULL) {
            Py_CLEAR(l);
            break;
        }
        PyList_SET_ITEM(l, (Py_ssize_t)i, t);
    }
    atd_assembly_destroy(a);
    atd_ctx_destroy(ctx);
    return l;
}

/* Solver settings of a run from keywords (None: the scenario's). */
typedef struct run_opts {
    const char *solver;
    PyObject *fixed_step, *fixed_events, *rtol, *atol, *max_step, *interval;
} run_opts;

static int opt_double(PyObject *o, double *out)
{
    if (o == NULL || o == Py_None) {
        return 0;
    }
    double v = PyFloat_AsDouble(o);
    if (v == -1.0 && PyErr_Occurred()) {
        return -1;
    }
    *out = v;
    return 0;
}

static int apply_run_opts(atd_scenario *s, const run_opts *r)
{
    if (r->solver != NULL) {
        if (strcmp(r->solver, "cvode") == 0) {
            s->solver.method = ATD_SOLVER_CVODE;
        } else if (strcmp(r->solver, "fixed") == 0) {
            s->solver.method = ATD_SOLVER_FIXED_STEP;
        } else {
            PyErr_Format(PyExc_ValueError, "solver '%s': allowed 'cvode' or 'fixed'", r->solver);
            return -1;
        }
    }
    if (r->fixed_events != NULL && r->fixed_events != Py_None) {
        const char *e = PyUnicode_AsUTF8(r->fixed_events);
        if (e == NULL) {
            return -1;
        }
        if (strcmp(e, "located") == 0) {
            s->solver.fixed.events = ATD_FIXED_EVENTS_LOCATED;
        } else if (strcmp(e, "grid") == 0) {
            s->solver.fixed.events = ATD_FIXED_EVENTS_GRID;
        } else {
            PyErr_Format(PyExc_ValueError, "fixed_events '%s': allowed 'located' or 'grid'", e);
            return -1;
        }
    }
    if (opt_double(r->fixed_step, &s->solver.fixed.step_s) != 0 ||
        opt_double(r->rtol, &s->solver.rtol) != 0 || opt_double(r->atol, &s->solver.atol) != 0 ||
        opt_double(r->max_step, &s->solver.max_step_s) != 0 ||
        opt_double(r->interval, &s->output_interval_s) != 0) {
        return -1;
    }
    return 0;
}

static PyObject *stats_dict(const atd_solver_stats *st)
{
    return Py_BuildValue("{sl,sl,sl,sl,sl,sl,sl,sl,sl,sl,sl,sl}", "steps", st->steps,
                         "rhs_evals", st->rhs_evals, "jac_evals", st->jac_evals, "root_evals",
                         st->root_evals, "error_test_fails", st->error_test_fails,
                         "nonlin_fails", st->nonlin_fails, "state_events", st->state_events,
                         "time_events", st->time_events, "reinits", st->reinits, "rows",
                         st->rows, "nonlin_iters", st->nonlin_iters, "lin_setups",
                         st->lin_setups);
}

static PyObject *audit_dict(const atd_energy_audit *a)
{
    PyObject *d = Py_BuildValue("{sd,sd}", "input_J", a->input_J, "residual_J", a->residual_J);
    for (size_t i = 0; d != NULL && i < a->n_terms && i < ATD_AUDIT_MAX_TERMS; i++) {
        PyObject *v = PyFloat_FromDouble(a->terms[i].value_J);
        if (v == NULL || PyDict_SetItemString(d, a->terms[i].name, v) != 0) {
            Py_XDECREF(v);
            Py_CLEAR(d);
            break;
        }
        Py_DECREF(v);
    }
    return d;
}

static PyObject *run_info(const atd_run_result *res)
{
    return Py_BuildValue("{sNsNsdsd}", "stats", stats_dict(&res->stats), "audit",
                         audit_dict(&res->audit), "t_end_s", res->t_end_s, "wall_s",
                         res->wall_s);
}

/* Rows to allocate for at first: the samples, and 1 % more and 64 for the event rows (two per
 * event), so that a run seldom grows its buffer (a growth copies it). */
static size_t expected_rows(const atd_scenario *s)
{
    double n = s->output_interval_s > 0.0 ? s->duration_s / s->output_interval_s + 2.0 : 16.0;
    n = n * 1.01 + 64.0;
    return n > 1.0e7 ? (size_t)1e7 : (size_t)n;
}

/* _run(solver=, fixed_step=, ...) -> (status, message, rows, info, interrupted) */
static PyObject *Scenario_run(ScenarioObject *o, PyObject *args, PyObject *kw)
{
    static char *kwlist[] = {"solver", "fixed_step", "fixed_events", "rtol", "atol",
                             "max_step", "output_interval", "rows", NULL};
    run_opts ro = {0};
    int want_rows = 1;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "|zOOOOOOp", kwlist, &ro.solver, &ro.fixed_step,
                                     &ro.fixed_events, &ro.rtol, &ro.atol, &ro.max_step,
                                     &ro.interval, &want_rows)) {
        return NULL;
    }
    /* The run's own copy of the description (without its profiles' points: the run only
     * reads them), so that the keywords leave the scenario as it is. */
    atd_scenario *s = malloc(sizeof *s);
    atd_ctx *ctx = atd_ctx_create();
    if (s == NULL || ctx == NULL) {
        free(s);
        atd_ctx_destroy(ctx);
        return PyErr_NoMemory();
    }
    memcpy(s, o->s, sizeof *s);
    if (apply_run_opts(s, &ro) != 0) {
        free(s);
        atd_ctx_destroy(ctx);
        return NULL;
    }
    size_t ny = 0;
    const atd_var *vars = atd_scenario_outputs_of(s, &ny);
    PyArray_Descr *d = row_descr(vars, ny);
    if (d == NULL) {
        free(s);
        atd_ctx_destroy(ctx);
        return NULL;
    }
    rowbuf rb;
    rowbuf_init(&rb, ctx, ny, want_rows ? expected_rows(s) : 0);
    atd_run_result res;
    memset(&res, 0, sizeof res);
    sigint_guard g;
    s->solver.cancel = sigint_begin(&g);
    int rc;
    Py_BEGIN_ALLOW_THREADS
    rc = atd_run_scenario(ctx, s, want_rows ? on_row : NULL, &rb, &res);
    Py_END_ALLOW_THREADS
    int hit = sigint_end(&g);
    forward_late_interrupt(hit, rc);
    free(s);
    PyObject *rows = rows_array(d, &rb);
    PyObject *final = NULL;
    if (rows != NULL && !want_rows) {
        final = PyList_New((Py_ssize_t)(res.ny < 64 ? res.ny : 64));
        for (size_t i = 0; final != NULL && i < res.ny && i < 64; i++) {
            PyList_SET_ITEM(final, (Py_ssize_t)i, PyFloat_FromDouble(res.final_row[i]));
        }
    }
    PyObject *info = rows ? run_info(&res) : NULL;
    if (info != NULL && final != NULL) {
        PyDict_SetItemString(info, "final_row", final);
    }
    Py_XDECREF(final);
    PyObject *st = rows && info ? status_tuple(ctx, rc) : NULL;
    atd_ctx_destroy(ctx);
    if (st == NULL) {
        Py_XDECREF(rows);
        Py_XDECREF(info);
        return NULL;
    }
    PyObject *r = Py_BuildValue("(OOONi)", PyTuple_GET_ITEM(st, 0), PyTuple_GET_ITEM(st, 1),
                                rows, info, hit);
    Py_DECREF(st);
    Py_DECREF(rows);
    return r;
}

static PyObject *Scenario_get_name(ScenarioObject *o, void *c)
{
    (void)c;
    return PyUnicode_FromString(o->s->name);
}

static int Scenario_set_name(ScenarioObject *o, PyObject *v, void *c)
{
    (void)c;
    const char *n = v ? PyUnicode_AsUTF8(v) : NULL;
    if (n == NULL) {
        if (!PyErr_Occurred()) {
            PyErr_SetString(PyExc_TypeError, "name cannot be deleted");
        }
        return -1;
    }
    if (strlen(n) >= sizeof o->s->name) {
        PyErr_Format(PyExc_ValueError, "name longer than %d characters", ATD_NAME_LEN - 1);
        return -1;
    }
    snprintf(o->s->name, sizeof o->s->name, "%s", n);
    return 0;
}

static PyObject *Scenario_get_kind(ScenarioObject *o, void *c)
{
    (void)c;
    return PyUnicode_FromString(o->s->kind == ATD_SCENARIO_RIG ? "rig" : "driveline");
}

static PyObject *Scenario_get_path(ScenarioObject *o, void *c)
{
    (void)c;
    return PyUnicode_FromString(o->s->path);
}

/* The scenario's times as attributes, one getter and setter per field. */
static int double_of(PyObject *v, double *out)
{
    if (v == NULL) {
        PyErr_SetString(PyExc_TypeError, "the attribute cannot be deleted");
        return -1;
    }
    double d = PyFloat_AsDouble(v);
    if (d == -1.0 && PyErr_Occurred()) {
        return -1;
    }
    *out = d;
    return 0;
}

#define SCENARIO_DOUBLE(field)                                                    \
    static PyObject *Scenario_get_##field(ScenarioObject *o, void *c)           \
    {                                                                             \
        (void)c;                                                                  \
        return PyFloat_FromDouble(o->s->field);                                   \
    }                                                                             \
    static int Scenario_set_##field(ScenarioObject *o, PyObject *v, void *c)     \
    {                                                                             \
        (void)c;                                                                  \
        return double_of(v, &o->s->field);                                        \
    }
SCENARIO_DOUBLE(t_start_s)
SCENARIO_DOUBLE(duration_s)
SCENARIO_DOUBLE(output_interval_s)
#undef SCENARIO_DOUBLE

static PyObject *Scenario_get_solver(ScenarioObject *o, void *c)
{
    (void)c;
    const atd_solver_opts *so = &o->s->solver;
    return Py_BuildValue("{sssdsdsdsdslsisssd}", "method",
                         so->method == ATD_SOLVER_FIXED_STEP ? "fixed" : "cvode", "rtol",
                         so->rtol, "atol", so->atol, "max_step_s", so->max_step_s,
                         "initial_step_s", so->initial_step_s, "max_num_steps",
                         so->max_num_steps, "max_order", so->max_order, "fixed_events",
                         so->fixed.events == ATD_FIXED_EVENTS_GRID ? "grid" : "located",
                         "fixed_step_s", so->fixed.step_s);
}

static PyMethodDef Scenario_methods[] = {
    {"_load", Scenario_load, METH_VARARGS | METH_CLASS, "Loads a scenario file."},
    {"_from_text", Scenario_from_text, METH_VARARGS | METH_CLASS,
     "A scenario from text in the file format: (name, text)."},
    {"copy", (PyCFunction)Scenario_copy, METH_NOARGS, "An independent copy."},
    {"get", (PyCFunction)Scenario_get, METH_VARARGS,
     "get(name) -> float: a parameter by its name ('vehicle.mass_kg'), in its unit."},
    {"set", (PyCFunction)Scenario_set, METH_VARARGS,
     "set(name, value): sets a parameter by its name, in its unit (range-checked)."},
    {"load_params", (PyCFunction)Scenario_load_params, METH_VARARGS,
     "load_params(path): loads every group of a parameter file over the scenario's."},
    {"validate", (PyCFunction)Scenario_validate, METH_NOARGS,
     "Checks the scenario against every rule of the description."},
    {"outputs", (PyCFunction)Scenario_outputs, METH_NOARGS,
     "outputs() -> [(name, unit, description)] of the rows."},
    {"_parameters", (PyCFunction)Scenario_parameters, METH_NOARGS,
     "[(name, unit, description, min, max, value)] of the assembly's parameters."},
    {"_run", (PyCFunction)(void (*)(void))Scenario_run, METH_VARARGS | METH_KEYWORDS,
     "_run(...) -> (status, message, rows, info, interrupted)."},
    {NULL, NULL, 0, NULL}};

static PyGetSetDef Scenario_getset[] = {
    {"name", (getter)Scenario_get_name, (setter)Scenario_set_name,
     "scenario name (output file stem)", NULL},
    {"kind", (getter)Scenario_get_kind, NULL, "'rig' or 'driveline'", NULL},
    {"path", (getter)Scenario_get_path, NULL, "file it was loaded from ('' otherwise)", NULL},
    {"t_start_s", (getter)Scenario_get_t_start_s, (setter)Scenario_set_t_start_s,
     "start time [s]", NULL},
    {"duration_s", (getter)Scenario_get_duration_s, (setter)Scenario_set_duration_s,
     "simulated time [s]", NULL},
    {"output_interval_s", (getter)Scenario_get_output_interval_s,
     (setter)Scenario_set_output_interval_s, "output row interval [s]", NULL},
    {"solver", (getter)Scenario_get_solver, NULL, "solver settings (a dict)", NULL},
    {NULL, NULL, NULL, NULL, NULL}};

static PyTypeObject ScenarioType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "atdrive._atdrive.Scenario",
    .tp_basicsize = sizeof(ScenarioObject),
    .tp_dealloc = (destructor)Scenario_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_BASETYPE,
    .tp_doc = "Scenario(kind='driveline'): a scenario with every default.",
    .tp_methods = Scenario_methods,
    .tp_getset = Scenario_getset,
    .tp_new = Scenario_new,
};

static int as_scenario(PyObject *o, void *out)
{
    if (!PyObject_TypeCheck(o, &ScenarioType)) {
        PyErr_SetString(PyExc_TypeError, "a Scenario is needed");
        return 0;
    }
    *(atd_scenario **)out = ((ScenarioObject *)o)->s;
    return 1;
}

/* ---- batch ------------------------------------------------------------------------------- */

typedef struct batch_plan {
    size_t *start;  /* variant i sets names[start[i] .. start[i+1]) */
    char **names;
    double *values;
} batch_plan;

static int batch_variant(void *user, size_t i, atd_scenario *s)
{
    const batch_plan *p = user;
    for (size_t k = p->start[i]; k < p->start[i + 1]; k++) {
        int rc = atd_scenario_set_param(NULL, s, p->names[k], p->values[k]);
        if (rc != ATD_OK) {
            return rc;
        }
    }
    return ATD_OK;
}

static void plan_free(batch_plan *p, size_t total)
{
    for (size_t k = 0; p->names != NULL && k < total; k++) {
        free(p->names[k]);
    }
    free(p->names);
    free(p->values);
    free(p->start);
}

/* _batch(scenario, variants: list of dicts, threads) -> (statuses, messages, final rows,
 * infos, interrupted). Every variant is checked (names, ranges) on a copy before the batch
 * starts, so that a bad one raises at once. */
static PyObject *py_batch(PyObject *self, PyObject *args)
{
    (void)self;
    atd_scenario *base;
    PyObject *variants;
    int threads = 0;
    if (!PyArg_ParseTuple(args, "O&O!i", as_scenario, &base, &PyList_Type, &variants,
                          &threads)) {
        return NULL;
    }
    size_t n = (size_t)PyList_GET_SIZE(variants), total = 0;
    for (size_t i = 0; i < n; i++) {
        PyObject *v = PyList_GET_ITEM(variants, (Py_ssize_t)i);
        if (!PyDict_Check(v)) {
            PyErr_Format(PyExc_TypeError, "variant %zu: a dict of parameter names and values "
                         "is needed", i);
            return NULL;
        }
        total += (size_t)PyDict_Size(v);
    }
    batch_plan p = {calloc(n + 1, sizeof(size_t)), calloc(total + 1, sizeof(char *)),
                    calloc(total + 1, sizeof(double))};
    atd_ctx *ctx = atd_ctx_create();
    atd_batch_result *res = calloc(n + 1, sizeof *res);
    if (p.start == NULL || p.names == NULL || p.values == NULL || ctx == NULL || res == NULL) {
        plan_free(&p, total);
        atd_ctx_destroy(ctx);
        free(res);
        return PyErr_NoMemory();
    }
    PyObject *out = NULL;
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        PyObject *v = PyList_GET_ITEM(variants, (Py_ssize_t)i), *key, *val;
        Py_ssize_t pos = 0;
        p.start[i] = k;
        while (PyDict_Next(v, &pos, &key, &val)) {
            const char *name = PyUnicode_AsUTF8(key);
            double x = name ? PyFloat_AsDouble(val) : 0.0;
            if (name == NULL || (x == -1.0 && PyErr_Occurred())) {
                goto done;
            }
            p.names[k] = strdup(name);
            if (p.names[k] == NULL) {
                PyErr_NoMemory();
                goto done;
            }
            p.values[k++] = x;
        }
    }
    p.start[n] = k;
    /* Names and ranges, on a copy of the description (parameters only: no profile is
     * touched, so the copy may share the points). */
    atd_scenario *scratch = malloc(sizeof *scratch);
    if (scratch == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    for (size_t i = 0; i < n; i++) {
        memcpy(scratch, base, sizeof *scratch);
        for (size_t j = p.start[i]; j < p.start[i + 1]; j++) {
            int rc = atd_scenario_set_param(ctx, scratch, p.names[j], p.values[j]);
            if (rc != ATD_OK) {
                atd_ctx_prefix(ctx, "variant %zu: ", i);
                free(scratch);
                raise_ctx(ctx, rc);
                goto done;
            }
        }
    }
    free(scratch);
    atd_scenario *b = malloc(sizeof *b);
    if (b == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    memcpy(b, base, sizeof *b);
    sigint_guard g;
    b->solver.cancel = sigint_begin(&g);
    Py_BEGIN_ALLOW_THREADS
    (void)atd_run_batch(ctx, b, n, batch_variant, &p, threads, res);
    Py_END_ALLOW_THREADS
    int hit = sigint_end(&g);
    free(b);
    size_t ny = 0;
    const atd_var *vars = atd_scenario_outputs_of(base, &ny);
    size_t nf = ny < 64 ? ny : 64;
    PyObject *st = PyList_New((Py_ssize_t)n), *msg = PyList_New((Py_ssize_t)n),
             *infos = PyList_New((Py_ssize_t)n);
    double *fin = malloc((n * (nf + 1) + 1) * sizeof *fin);
    int ok = st && msg && infos && fin;
    for (size_t i = 0; ok && i < n; i++) {
        PyObject *a = PyLong_FromLong(res[i].status);
        PyObject *m = PyUnicode_DecodeUTF8(res[i].message, (Py_ssize_t)strlen(res[i].message),
                                           "replace");
        PyObject *inf = run_info(&res[i].run);
        ok = a && m && inf;
        if (!ok) {
            Py_XDECREF(a);
            Py_XDECREF(m);
            Py_XDECREF(inf);
            break;
        }
        PyList_SET_ITEM(st, (Py_ssize_t)i, a);
        PyList_SET_ITEM(msg, (Py_ssize_t)i, m);
        PyList_SET_ITEM(infos, (Py_ssize_t)i, inf);
        /* nf comes from atd_scenario_outputs_of, through its pointer argument. */
        /* cppcheck-suppress knownConditionTrueFalse */
        for (size_t j = 0; j < nf; j++) {
            fin[i * (nf + 1) + j] = res[i].status == ATD_OK ? res[i].run.final_row[j] : NAN;
        }
        fin[i * (nf + 1) + nf] = (double)ATD_ROW_SAMPLE;
    }
    PyObject *rows = ok ? array_over(row_descr(vars, nf), fin, n, nf + 1, 0) : NULL;
    if (!ok) {
        free(fin);
    }
    if (rows != NULL) {
        out = Py_BuildValue("(OOOOi)", st, msg, rows, infos, hit);
        Py_DECREF(rows);
    } else if (!PyErr_Occurred()) {
        PyErr_NoMemory();
    }
    Py_XDECREF(st);
    Py_XDECREF(msg);
    Py_XDECREF(infos);
done:
    plan_free(&p, total);
    atd_ctx_destroy(ctx);
    free(res);
    return out;
}

/* ---- converter map ----------------------------------------------------------------------- */

/* _converter_map(scenario or None, rpm, sr_min, sr_max, sr_step) -> structured array; the grid
 * and columns of `atdrive map`. */
static PyObject *py_converter_map(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *so;
    double rpm, sr_min, sr_max, sr_step;
    if (!PyArg_ParseTuple(args, "Odddd", &so, &rpm, &sr_min, &sr_max, &sr_step)) {
        return NULL;
    }
    atd_converter_params p;
    if (so == Py_None) {
        atd_converter_params_default(&p);
    } else {
        atd_scenario *s;
        if (!as_scenario(so, &s)) {
            return NULL;
        }
        p = s->converter;
    }
    if (!(sr_step > 0.0) || !(sr_max >= sr_min) || !(rpm > 0.0) || !isfinite(rpm) ||
        !isfinite(sr_min) || !isfinite(sr_max)) {
        PyErr_SetString(PyExc_ValueError, "converter_map: a pump speed > 0, sr_max >= sr_min "
                        "and sr_step > 0 are needed");
        return NULL;
    }
    double npoints = floor((sr_max - sr_min) / sr_step + 1e-9) + 1.0;
    if (npoints > 1.0e7) {
        PyErr_Format(PyExc_ValueError, "converter_map: %.0f points requested; at most 1e7 "
                     "allowed (raise sr_step)", npoints);
        return NULL;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return PyErr_NoMemory();
    }
    atd_converter tc;
    int rc = atd_converter_init(ctx, &tc, &p);
    if (rc != ATD_OK) {
        PyObject *r = raise_ctx(ctx, rc);
        atd_ctx_destroy(ctx);
        return r;
    }
    size_t n = (size_t)npoints;
    double *buf = malloc((n + 1) * ATD_MAP_NCOLS * sizeof *buf);
    if (buf == NULL) {
        atd_ctx_destroy(ctx);
        return PyErr_NoMemory();
    }
    double wp = rpm * 3.14159265358979323846 / 30.0;
    Py_BEGIN_ALLOW_THREADS
    for (size_t k = 0; k < n && rc == ATD_OK; k++) {
        double sr = sr_min + (double)k * sr_step;
        rc = atd_map_point(&tc, wp, sr, buf + k * ATD_MAP_NCOLS);
        if (rc != ATD_OK) {
            atd_ctx_error(ctx, rc, "map: no steady state at speed ratio %.6g", sr);
        }
    }
    Py_END_ALLOW_THREADS
    if (rc != ATD_OK) {
        free(buf);
        PyObject *r = raise_ctx(ctx, rc);
        atd_ctx_destroy(ctx);
        return r;
    }
    atd_ctx_destroy(ctx);
    const char *names[ATD_MAP_NCOLS];
    for (size_t c = 0; c < ATD_MAP_NCOLS; c++) {
        names[c] = atd_map_columns[c].name;
    }
    /* The map's dtype has no event_kind: built here from the names alone. */
    PyObject *list = PyList_New(ATD_MAP_NCOLS);
    for (size_t c = 0; list != NULL && c < ATD_MAP_NCOLS; c++) {
        PyList_SET_ITEM(list, (Py_ssize_t)c, Py_BuildValue("(ss)", names[c], "<f8"));
    }
    PyArray_Descr *d = NULL;
    if (list == NULL || !PyArray_DescrConverter(list, &d)) {
        Py_XDECREF(list);
        free(buf);
        return NULL;
    }
    Py_DECREF(list);
    return array_over(d, buf, n, ATD_MAP_NCOLS, 0);
}

/* ---- cycles ------------------------------------------------------------------------------ */

typedef struct CycleObject {
    PyObject_HEAD
    atd_cycle *c;
} CycleObject;

static PyTypeObject CycleType;

static void Cycle_dealloc(CycleObject *o)
{
    atd_cycle_destroy(o->c);
    Py_TYPE(o)->tp_free((PyObject *)o);
}

static PyObject *cycle_wrap(PyTypeObject *type, atd_cycle *c)
{
    CycleObject *o = (CycleObject *)type->tp_alloc(type, 0);
    if (o == NULL) {
        atd_cycle_destroy(c);
        return NULL;
    }
    o->c = c;
    return (PyObject *)o;
}

static PyObject *Cycle_load(PyObject *cls, PyObject *args)
{
    PyObject *pathobj = NULL;
    if (!PyArg_ParseTuple(args, "O&", PyUnicode_FSConverter, &pathobj)) {
        return NULL;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        Py_DECREF(pathobj);
        return PyErr_NoMemory();
    }
    atd_cycle *c = atd_cycle_load(ctx, PyBytes_AS_STRING(pathobj));
    PyObject *r = c ? cycle_wrap((PyTypeObject *)cls, c) : raise_ctx(ctx, atd_ctx_status(ctx));
    atd_ctx_destroy(ctx);
    Py_DECREF(pathobj);
    return r;
}

/* _from_arrays(name, t_s, v_m_s, grade or None): a cycle built in code, validated. */
static PyObject *Cycle_from_arrays(PyObject *cls, PyObject *args)
{
    const char *name;
    PyObject *to, *vo, *go;
    if (!PyArg_ParseTuple(args, "sOOO", &name, &to, &vo, &go)) {
        return NULL;
    }
    PyArrayObject *t = (PyArrayObject *)PyArray_FROMANY(to, NPY_DOUBLE, 1, 1, NPY_ARRAY_CARRAY_RO);
    PyArrayObject *v = t ? (PyArrayObject *)PyArray_FROMANY(vo, NPY_DOUBLE, 1, 1,
                                                            NPY_ARRAY_CARRAY_RO)
                         : NULL;
    PyArrayObject *gr = v && go != Py_None ? (PyArrayObject *)PyArray_FROMANY(
                                                 go, NPY_DOUBLE, 1, 1, NPY_ARRAY_CARRAY_RO)
                                           : NULL;
    PyObject *r = NULL;
    atd_ctx *ctx = NULL;
    if (t == NULL || v == NULL || (go != Py_None && gr == NULL)) {
        goto out;
    }
    size_t n = (size_t)PyArray_DIM(t, 0);
    if ((size_t)PyArray_DIM(v, 0) != n || (gr && (size_t)PyArray_DIM(gr, 0) != n)) {
        PyErr_SetString(PyExc_ValueError, "t_s, v_m_s (and grade) need the same length");
        goto out;
    }
    ctx = atd_ctx_create();
    if (ctx == NULL) {
        PyErr_NoMemory();
        goto out;
    }
    atd_cycle *c = atd_cycle_create(ctx, name, n, gr != NULL);
    if (c == NULL) {
        raise_ctx(ctx, atd_ctx_status(ctx));
        goto out;
    }
    memcpy(c->t_s, PyArray_DATA(t), n * sizeof(double));
    memcpy(c->v_m_s, PyArray_DATA(v), n * sizeof(double));
    if (gr) {
        memcpy(c->grade, PyArray_DATA(gr), n * sizeof(double));
    }
    int rc = atd_cycle_validate(ctx, c);
    if (rc != ATD_OK) {
        atd_cycle_destroy(c);
        raise_ctx(ctx, rc);
        goto out;
    }
    r = cycle_wrap((PyTypeObject *)cls, c);
out:
    atd_ctx_destroy(ctx);
    Py_XDECREF(t);
    Py_XDECREF(v);
    Py_XDECREF(gr);
    return r;
}

static PyObject *vector_copy(const double *x, size_t n)
{
    npy_intp dims[1] = {(npy_intp)n};
    PyObject *a = PyArray_SimpleNew(1, dims, NPY_DOUBLE);
    if (a != NULL && n > 0) {
        memcpy(PyArray_DATA((PyArrayObject *)a), x, n * sizeof *x);
    }
    return a;
}

static PyObject *Cycle_get_name(CycleObject *o, void *c)
{
    (void)c;
    return PyUnicode_FromString(o->c->name);
}

static PyObject *Cycle_get_t(CycleObject *o, void *c)
{
    (void)c;
    return vector_copy(o->c->t_s, o->c->n);
}

static PyObject *Cycle_get_v(CycleObject *o, void *c)
{
    (void)c;
    return vector_copy(o->c->v_m_s, o->c->n);
}

static PyObject *Cycle_get_grade(CycleObject *o, void *c)
{
    (void)c;
    if (o->c->grade == NULL) {
        Py_RETURN_NONE;
    }
    return vector_copy(o->c->grade, o->c->n);
}

static PyObject *Cycle_get_phases(CycleObject *o, void *c)
{
    (void)c;
    PyObject *l = PyList_New((Py_ssize_t)o->c->n_phases);
    for (size_t i = 0; l != NULL && i < o->c->n_phases; i++) {
        PyObject *t = Py_BuildValue("(sdd)", o->c->phase[i].name, o->c->phase[i].start_s,
                                    o->c->phase[i].end_s);
        if (t == NULL) {
            Py_CLEAR(l);
            break;
        }
        PyList_SET_ITEM(l, (Py_ssize_t)i, t);
    }
    return l;
}

static PyObject *Cycle_get_duration(CycleObject *o, void *c)
{
    (void)c;
    return PyFloat_FromDouble(atd_cycle_duration(o->c));
}

static PyObject *Cycle_speed(CycleObject *o, PyObject *args)
{
    double t;
    if (!PyArg_ParseTuple(args, "d", &t)) {
        return NULL;
    }
    return PyFloat_FromDouble(atd_cycle_speed(o->c, t));
}

static PyObject *Cycle_distance(CycleObject *o, PyObject *args)
{
    double t;
    if (!PyArg_ParseTuple(args, "d", &t)) {
        return NULL;
    }
    return PyFloat_FromDouble(atd_cycle_distance(o->c, t));
}

static PyObject *quality_dict(const atd_trace_quality *q)
{
    return Py_BuildValue("{sd,sd,sd,sd,sd,sd,sd,sd,sd,sd,sd,sd,sd}", "duration_s",
                         q->duration_s, "time_outside_s", q->time_outside_s, "max_outside_m_s",
                         q->max_outside_m_s, "target_distance_m", q->target_distance_m,
                         "driven_distance_m", q->driven_distance_m, "target_energy_J",
                         q->target_energy_J, "driven_energy_J", q->driven_energy_J, "er_pct",
                         q->er_pct, "dr_pct", q->dr_pct, "eer_pct", q->eer_pct, "ascr_pct",
                         q->ascr_pct, "iwr_pct", q->iwr_pct, "rmsse_m_s", q->rmsse_m_s);
}

static PyObject *cycle_result_dict(const atd_cycle_result *r)
{
    PyObject *spans = PyList_New((Py_ssize_t)r->n_spans);
    for (size_t i = 0; spans != NULL && i < r->n_spans; i++) {
        const atd_cycle_span *s = &r->span[i];
        PyObject *d = Py_BuildValue("{ss,sd,sd,sd,sd,sd,sd,sd,sd,sd,sN}", "name", s->name,
                                    "start_s", s->start_s, "end_s", s->end_s, "distance_m",
                                    s->distance_m, "fuel_kg", s->fuel_kg, "fuel_L", s->fuel_L,
                                    "l_per_100km", s->l_per_100km, "mpg_us", s->mpg_us,
                                    "km_per_L", s->km_per_L, "co2_g_km", s->co2_g_km,
                                    "quality", quality_dict(&s->quality));
        if (d == NULL) {
            Py_CLEAR(spans);
            break;
        }
        PyList_SET_ITEM(spans, (Py_ssize_t)i, d);
    }
    int ng = r->n_gears < 0 ? 0 : r->n_gears > ATD_MAX_GEARS ? ATD_MAX_GEARS : r->n_gears;
    PyObject *gears = PyList_New(ng + 1);
    for (int g = 0; gears != NULL && g <= ng; g++) {
        PyList_SET_ITEM(gears, g, PyFloat_FromDouble(r->time_in_gear_s[g]));
    }
    if (spans == NULL || gears == NULL) {
        Py_XDECREF(spans);
        Py_XDECREF(gears);
        return NULL;
    }
    return Py_BuildValue("{sN,sN,si,sd,sd,sd,sl,sl,sd,sn,sN}", "spans", spans, "time_in_gear_s",
                         gears, "n_gears", r->n_gears, "time_locked_s", r->time_locked_s,
                         "time_slipping_s", r->time_slipping_s, "time_fuel_cut_s",
                         r->time_fuel_cut_s, "shifts", r->shifts, "lockups",
                         r->lockups, "fuel_density_kg_L", r->fuel_density_kg_L, "rows",
                         (Py_ssize_t)r->rows, "run", run_info(&r->run));
}

/* _run(scenario, interval, solver=, fixed_step=, ...) -> (status, message, rows, result,
 * interrupted): the cycle applied to a copy of the scenario (a driveline), as atdrive
 * cycle does. */
static PyObject *Cycle_run(CycleObject *o, PyObject *args, PyObject *kw)
{
    static char *kwlist[] = {"scenario", "solver", "fixed_step", "fixed_events", "rtol",
                             "atol", "max_step", "output_interval", NULL};
    atd_scenario *base;
    run_opts ro = {0};
    if (!PyArg_ParseTupleAndKeywords(args, kw, "O&|zOOOOOO", kwlist, as_scenario, &base,
                                     &ro.solver, &ro.fixed_step, &ro.fixed_events, &ro.rtol,
                                     &ro.atol, &ro.max_step, &ro.interval)) {
        return NULL;
    }
    atd_ctx *ctx = atd_ctx_create();
    if (ctx == NULL) {
        return PyErr_NoMemory();
    }
    atd_scenario *s = atd_scenario_copy(ctx, base);
    if (s == NULL) {
        PyObject *r = raise_ctx(ctx, ATD_ERR_NOMEM);
        atd_ctx_destroy(ctx);
        return r;
    }
    int rc = atd_cycle_apply(ctx, o->c, s);
    if (rc != ATD_OK) {
        atd_scenario_destroy(s);
        PyObject *r = raise_ctx(ctx, rc);
        atd_ctx_destroy(ctx);
        return r;
    }
    snprintf(s->name, sizeof s->name, "%s", o->c->name);
    if (apply_run_opts(s, &ro) != 0) {
        atd_scenario_destroy(s);
        atd_ctx_destroy(ctx);
        return NULL;
    }
    rc = atd_scenario_validate(ctx, s);
    if (rc != ATD_OK) {
        atd_scenario_destroy(s);
        PyObject *r = raise_ctx(ctx, rc);
        atd_ctx_destroy(ctx);
        return r;
    }
    size_t ny = 0;
    const atd_var *vars = atd_scenario_outputs_of(s, &ny);
    PyArray_Descr *d = row_descr(vars, ny);
    atd_cycle_result *res = calloc(1, sizeof *res);
    if (d == NULL || res == NULL) {
        Py_XDECREF(d);
        free(res);
        atd_scenario_destroy(s);
        atd_ctx_destroy(ctx);
        return d ? PyErr_NoMemory() : NULL;
    }
    rowbuf rb;
    rowbuf_init(&rb, ctx, ny, expected_rows(s));
    sigint_guard g;
    s->solver.cancel = sigint_begin(&g);
    Py_BEGIN_ALLOW_THREADS
    rc = atd_cycle_run(ctx, o->c, s, on_row, &rb, res);
    Py_END_ALLOW_THREADS
    int hit = sigint_end(&g);
    forward_late_interrupt(hit, rc);
    atd_scenario_destroy(s);
    PyObject *rows = rows_array(d, &rb);
    PyObject *info = rows ? cycle_result_dict(res) : NULL;
    PyObject *outs = info ? var_list(vars, ny) : NULL;
    if (outs == NULL || PyDict_SetItemString(info, "outputs", outs) != 0) {
        Py_CLEAR(info);
    }
    Py_XDECREF(outs);
    free(res);
    PyObject *st = info ? status_tuple(ctx, rc) : NULL;
    atd_ctx_destroy(ctx);
    if (st == NULL) {
        Py_XDECREF(rows);
        Py_XDECREF(info);
        return NULL;
    }
    PyObject *r = Py_BuildValue("(OOONi)", PyTuple_GET_ITEM(st, 0), PyTuple_GET_ITEM(st, 1),
                                rows, info, hit);
    Py_DECREF(st);
    Py_DECREF(rows);
    return r;
}

static PyMethodDef Cycle_methods[] = {
    {"_load", Cycle_load, METH_VARARGS | METH_CLASS, "Loads a cycle file."},
    {"_from_arrays", Cycle_from_arrays, METH_VARARGS | METH_CLASS,
     "(name, t_s, v_m_s, grade or None): a cycle built in code."},
    {"speed", (PyCFunction)Cycle_speed, METH_VARARGS, "speed(t) [m/s] of the trace."},
    {"distance", (PyCFunction)Cycle_distance, METH_VARARGS,
     "distance(t) [m] of the trace from its start."},
    {"_run", (PyCFunction)(void (*)(void))Cycle_run, METH_VARARGS | METH_KEYWORDS,
     "_run(scenario, ...) -> (status, message, rows, result, interrupted)."},
    {NULL, NULL, 0, NULL}};

static PyGetSetDef Cycle_getset[] = {
    {"name", (getter)Cycle_get_name, NULL, "cycle name", NULL},
    {"t_s", (getter)Cycle_get_t, NULL, "times [s] (a copy)", NULL},
    {"v_m_s", (getter)Cycle_get_v, NULL, "speeds [m/s] (a copy)", NULL},
    {"grade", (getter)Cycle_get_grade, NULL, "road grade [-] or None", NULL},
    {"phases", (getter)Cycle_get_phases, NULL, "[(name, start_s, end_s)]", NULL},
    {"duration_s", (getter)Cycle_get_duration, NULL, "duration [s]", NULL},
    {NULL, NULL, NULL, NULL, NULL}};

static PyTypeObject CycleType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "atdrive._atdrive.Cycle",
    .tp_basicsize = sizeof(CycleObject),
    .tp_dealloc = (destructor)Cycle_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_BASETYPE,
    .tp_doc = "A drive cycle (Cycle.load(path) or Cycle.from_arrays(...)).",
    .tp_methods = Cycle_methods,
    .tp_getset = Cycle_getset,
};

/* ---- the fixed-step handle --------------------------------------------------------------- */

typedef struct StepperObject {
    PyObject_HEAD
    atd_ctx *ctx;
    atd_assembly *a;
    const atd_model *m;
    atd_fixed *f;
    double t_end, interval;
    double *u, *y;
    rowbuf rows;
    PyArray_Descr *descr;
    volatile sig_atomic_t cancel;
} StepperObject;

static PyTypeObject StepperType;

static void Stepper_dealloc(StepperObject *o)
{
    atd_fixed_destroy(o->f);
    atd_assembly_destroy(o->a);
    atd_ctx_destroy(o->ctx);
    free(o->u);
    free(o->y);
    free(o->rows.buf);
    Py_XDECREF(o->descr);
    Py_TYPE(o)->tp_free((PyObject *)o);
}

/* The profile that feeds the input called name until a host sets the inputs. */
static const atd_profile *start_profile(const atd_scenario *s, const char *name)
{
    if (s->kind == ATD_SCENARIO_RIG) {
        return strcmp(name, "pump_torque_Nm") == 0   ? &s->rig.pump_torque_Nm
               : strcmp(name, "lockup_command") == 0 ? &s->rig.lockup_command
                                                     : NULL;
    }
    return strcmp(name, "throttle_deg") == 0 ? &s->driveline.throttle_deg
           : strcmp(name, "brake_Nm") == 0   ? &s->driveline.brake_Nm
           : strcmp(name, "selector") == 0   ? &s->driveline.selector
                                             : NULL;
}

/* FixedStepper(scenario, step_s=None, t_end=None, output_interval_s=None, rows=True) */
static PyObject *Stepper_new(PyTypeObject *type, PyObject *args, PyObject *kw)
{
    static char *kwlist[] = {"scenario", "step_s", "t_end", "output_interval_s", "rows", NULL};
    atd_scenario *sc;
    PyObject *step = Py_None, *tend = Py_None, *interval = Py_None;
    int keep_rows = 1;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "O&|OOOp", kwlist, as_scenario, &sc, &step,
                                     &tend, &interval, &keep_rows)) {
        return NULL;
    }
    StepperObject *o = (StepperObject *)type->tp_alloc(type, 0);
    if (o == NULL) {
        return NULL;
    }
    o->ctx = atd_ctx_create();
    if (o->ctx == NULL) {
        Py_DECREF(o);
        return PyErr_NoMemory();
    }
    atd_solver_opts opts = sc->solver;
    opts.method = ATD_SOLVER_FIXED_STEP;
    opts.cancel = &o->cancel;
    o->t_end = sc->t_start_s + sc->duration_s;
    o->interval = sc->output_interval_s;
    if (opt_double(step, &opts.fixed.step_s) != 0 || opt_double(tend, &o->t_end) != 0 ||
        opt_double(interval, &o->interval) != 0) {
        Py_DECREF(o);
        return NULL;
    }
    o->a = atd_assembly_create(o->ctx, sc);
    if (o->a == NULL) {
        raise_ctx(o->ctx, atd_ctx_status(o->ctx));
        Py_DECREF(o);
        return NULL;
    }
    o->m = atd_assembly_model(o->a);
    size_t ny = o->m->ny;
    o->descr = row_descr(o->m->output_vars, ny);
    o->u = calloc(o->m->nu + 1, sizeof *o->u);
    o->y = calloc(ny + 1, sizeof *o->y);
    double *x = calloc(o->m->nx + 1, sizeof *x);
    if (o->descr == NULL || o->u == NULL || o->y == NULL || x == NULL) {
        free(x);
        Py_DECREF(o);
        return PyErr_Occurred() ? NULL : PyErr_NoMemory();
    }
    rowbuf_init(&o->rows, o->ctx, ny, 256);
    /* The inputs the scenario's profiles give at the start: the values a host changes. */
    for (size_t i = 0; i < o->m->nu; i++) {
        const atd_profile *p = start_profile(sc, o->m->input_vars[i].name);
        o->u[i] = p != NULL && p->n > 0 ? atd_profile_eval(p, sc->t_start_s) : 0.0;
    }
    int rc = o->m->ops->initialize(o->m->self, sc->t_start_s, x) == 0
                 ? ATD_OK
                 : atd_ctx_status(o->ctx) != ATD_OK ? atd_ctx_status(o->ctx) : ATD_ERR_MODEL;
    if (rc == ATD_OK) {
        o->f = atd_fixed_create(o->ctx, o->m, &opts);
        rc = o->f ? atd_fixed_start(o->f, sc->t_start_s, o->t_end, o->interval, x,
                                    keep_rows ? on_row : NULL, &o->rows)
                  : atd_ctx_status(o->ctx);
    }
    free(x);
    if (rc != ATD_OK) {
        raise_ctx(o->ctx, rc);
        Py_DECREF(o);
        return NULL;
    }
    return (PyObject *)o;
}

/* step(n=1) -> time: n grid steps (fewer at t_end). */
static PyObject *Stepper_step(StepperObject *o, PyObject *args)
{
    Py_ssize_t n = 1;
    if (!PyArg_ParseTuple(args, "|n", &n)) {
        return NULL;
    }
    int rc = ATD_OK;
    if (n > 64) {
        sigint_guard g;
        const volatile sig_atomic_t *flag = sigint_begin(&g);
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t i = 0; i < n && rc == ATD_OK && atd_fixed_time(o->f) < o->t_end; i++) {
            rc = *flag ? atd_ctx_error(o->ctx, ATD_ERR_INTERRUPTED, "stepping interrupted at "
                                       "t = %.9g s", atd_fixed_time(o->f))
                       : atd_fixed_step(o->f);
        }
        Py_END_ALLOW_THREADS
        (void)sigint_end(&g);
    } else {
        for (Py_ssize_t i = 0; i < n && rc == ATD_OK && atd_fixed_time(o->f) < o->t_end; i++) {
            rc = atd_fixed_step(o->f);
        }
    }
    if (rc != ATD_OK) {
        return raise_ctx(o->ctx, rc);
    }
    return PyFloat_FromDouble(atd_fixed_time(o->f));
}

/* set_inputs(u): the model's nu inputs from now on (the host takes over from the profiles);
 * a change of a discrete input starts a new segment at the current time, whose initial event
 * iteration is the model's event update (atdrive/model.h). */
static PyObject *Stepper_set_inputs(StepperObject *o, PyObject *arg)
{
    PyArrayObject *u = (PyArrayObject *)PyArray_FROMANY(arg, NPY_DOUBLE, 1, 1,
                                                        NPY_ARRAY_CARRAY_RO);
    if (u == NULL) {
        return NULL;
    }
    size_t nu = o->m->nu;
    if ((size_t)PyArray_DIM(u, 0) != nu) {
        PyErr_Format(PyExc_ValueError, "%zu inputs given; the model has %zu", 
                     (size_t)PyArray_DIM(u, 0), nu);
        Py_DECREF(u);
        return NULL;
    }
    const double *nv = PyArray_DATA(u);
    int discrete_changed = 0;
    for (size_t i = 0; i < nu; i++) {
        if (o->m->input_info[i].discrete && nv[i] != o->u[i]) {
            discrete_changed = 1;
        }
    }
    double t = atd_fixed_time(o->f);
    int rc = o->m->ops->set_inputs(o->m->self, t, nv) == 0
                 ? ATD_OK
                 : atd_ctx_status(o->ctx) != ATD_OK ? atd_ctx_status(o->ctx) : ATD_ERR_INVALID;
    if (rc == ATD_OK) {
        memcpy(o->u, nv, nu * sizeof *nv);
        if (discrete_changed && t < o->t_end) {
            size_t nx = o->m->nx;
            double *x = malloc((nx + 1) * sizeof *x);
            if (x == NULL) {
                Py_DECREF(u);
                return PyErr_NoMemory();
            }
            memcpy(x, atd_fixed_state(o->f), nx * sizeof *x);
            rc = atd_fixed_start(o->f, t, o->t_end, o->interval, x,
                                 o->rows.buf || o->rows.cap ? on_row : NULL, &o->rows);
            free(x);
        }
    }
    Py_DECREF(u);
    if (rc != ATD_OK) {
        return raise_ctx(o->ctx, rc);
    }
    return PyBool_FromLong(discrete_changed);
}

static PyObject *Stepper_outputs(StepperObject *o, PyObject *unused)
{
    (void)unused;
    double t = atd_fixed_time(o->f);
    if (o->m->ops->outputs(o->m->self, t, atd_fixed_state(o->f), o->y) != 0) {
        return raise_ctx(o->ctx, atd_ctx_status(o->ctx) ? atd_ctx_status(o->ctx)
                                                        : ATD_ERR_MODEL);
    }
    return vector_copy(o->y, o->m->ny);
}

static PyObject *Stepper_rows(StepperObject *o, PyObject *unused)
{
    (void)unused;
    Py_INCREF(o->descr);
    return array_over(o->descr, o->rows.buf, o->rows.n, o->rows.width, 1);
}

static PyObject *Stepper_stats(StepperObject *o, PyObject *unused)
{
    (void)unused;
    atd_solver_stats st;
    atd_fixed_get_stats(o->f, &st);
    return stats_dict(&st);
}

static PyObject *Stepper_get_time(StepperObject *o, void *c)
{
    (void)c;
    return PyFloat_FromDouble(atd_fixed_time(o->f));
}

static PyObject *Stepper_get_t_end(StepperObject *o, void *c)
{
    (void)c;
    return PyFloat_FromDouble(o->t_end);
}

static PyObject *Stepper_get_state(StepperObject *o, void *c)
{
    (void)c;
    return vector_copy(atd_fixed_state(o->f), o->m->nx);
}

static PyObject *Stepper_get_u(StepperObject *o, void *c)
{
    (void)c;
    return vector_copy(o->u, o->m->nu);
}

static PyObject *Stepper_get_state_names(StepperObject *o, void *c)
{
    (void)c;
    PyObject *l = PyList_New((Py_ssize_t)o->m->nx);
    for (size_t i = 0; l != NULL && i < o->m->nx; i++) {
        PyList_SET_ITEM(l, (Py_ssize_t)i, PyUnicode_FromString(o->m->state_names[i]));
    }
    return l;
}

static PyObject *Stepper_get_inputs(StepperObject *o, void *c)
{
    (void)c;
    PyObject *l = PyList_New((Py_ssize_t)o->m->nu);
    for (size_t i = 0; l != NULL && i < o->m->nu; i++) {
        const atd_var *v = &o->m->input_vars[i];
        const atd_input_info *in = &o->m->input_info[i];
        PyList_SET_ITEM(l, (Py_ssize_t)i,
                        Py_BuildValue("(sssddi)", v->name, v->unit, v->description, in->min,
                                      in->max, in->discrete));
    }
    return l;
}

static PyObject *Stepper_get_outputs_vars(StepperObject *o, void *c)
{
    (void)c;
    return var_list(o->m->output_vars, o->m->ny);
}

static PyMethodDef Stepper_methods[] = {
    {"step", (PyCFunction)Stepper_step, METH_VARARGS,
     "step(n=1) -> time: advances n grid steps (not beyond t_end)."},
    {"_set_inputs", (PyCFunction)Stepper_set_inputs, METH_O,
     "_set_inputs(u) -> bool: sets every input; True when a discrete input changed."},
    {"outputs", (PyCFunction)Stepper_outputs, METH_NOARGS,
     "outputs() -> array: the output row at the current time and state."},
    {"_rows", (PyCFunction)Stepper_rows, METH_NOARGS, "The rows so far (a copy)."},
    {"stats", (PyCFunction)Stepper_stats, METH_NOARGS, "Counters since the last start."},
    {NULL, NULL, 0, NULL}};

static PyGetSetDef Stepper_getset[] = {
    {"time", (getter)Stepper_get_time, NULL, "time reached [s]", NULL},
    {"t_end", (getter)Stepper_get_t_end, NULL, "end of the run [s]", NULL},
    {"state", (getter)Stepper_get_state, NULL, "state at time (a copy)", NULL},
    {"inputs", (getter)Stepper_get_u, NULL,
     "the inputs now: the last set, or the scenario's profiles at the start", NULL},
    {"state_names", (getter)Stepper_get_state_names, NULL, "names of the states", NULL},
    {"input_vars", (getter)Stepper_get_inputs, NULL,
     "[(name, unit, description, min, max, discrete)]", NULL},
    {"output_vars", (getter)Stepper_get_outputs_vars, NULL, "[(name, unit, description)]",
     NULL},
    {NULL, NULL, NULL, NULL, NULL}};

static PyTypeObject StepperType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "atdrive._atdrive.FixedStepper",
    .tp_basicsize = sizeof(StepperObject),
    .tp_dealloc = (destructor)Stepper_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_BASETYPE,
    .tp_doc = "FixedStepper(scenario, step_s=None, t_end=None, output_interval_s=None, "
              "rows=True): the fixed-step handle.",
    .tp_methods = Stepper_methods,
    .tp_getset = Stepper_getset,
    .tp_new = Stepper_new,
};

/* ---- module ------------------------------------------------------------------------------ */

/* _c_run_times(scenario, n) -> [seconds]: n runs of the scenario as a C host makes them
 * (atd_run_scenario, its rows collected in memory by a C callback, then freed), timed in C:
 * the baseline of python/bench/bench_python.py, in the same process as the Python runs. */
static PyObject *py_c_run_times(PyObject *self, PyObject *args)
{
    (void)self;
    atd_scenario *s;
    Py_ssize_t n;
    if (!PyArg_ParseTuple(args, "O&n", as_scenario, &s, &n) || n < 0) {
        return n < 0 ? PyErr_Format(PyExc_ValueError, "n >= 0 needed") : NULL;
    }
    double *times = malloc(((size_t)n + 1) * sizeof *times);
    atd_ctx *ctx = atd_ctx_create();
    if (times == NULL || ctx == NULL) {
        free(times);
        atd_ctx_destroy(ctx);
        return PyErr_NoMemory();
    }
    size_t ny = 0;
    (void)atd_scenario_outputs_of(s, &ny);
    int rc = ATD_OK;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t i = 0; i < n && rc == ATD_OK; i++) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        rowbuf rb;
        rowbuf_init(&rb, ctx, ny, expected_rows(s));
        rc = atd_run_scenario(ctx, s, on_row, &rb, NULL);
        free(rb.buf);
        clock_gettime(CLOCK_MONOTONIC, &b);
        times[i] = (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
    }
    Py_END_ALLOW_THREADS
    PyObject *l = rc == ATD_OK ? PyList_New(n) : raise_ctx(ctx, rc);
    for (Py_ssize_t i = 0; l != NULL && i < n; i++) {
        PyList_SET_ITEM(l, i, PyFloat_FromDouble(times[i]));
    }
    free(times);
    atd_ctx_destroy(ctx);
    return l;
}

static PyObject *py_status_name(PyObject *self, PyObject *args)
{
    (void)self;
    int st;
    if (!PyArg_ParseTuple(args, "i", &st)) {
        return NULL;
    }
    return Py_BuildValue("(ss)", atd_status_name(st), atd_status_string(st));
}

static PyObject *py_batch_parallel(PyObject *self, PyObject *unused)
{
    (void)self;
    (void)unused;
    return PyBool_FromLong(atd_batch_parallel());
}

static PyMethodDef module_methods[] = {
    {"_batch", py_batch, METH_VARARGS,
     "_batch(scenario, variants, threads) -> (statuses, messages, final, infos, interrupted)"},
    {"_converter_map", py_converter_map, METH_VARARGS,
     "_converter_map(scenario or None, rpm, sr_min, sr_max, sr_step) -> structured array"},
    {"_c_run_times", py_c_run_times, METH_VARARGS,
     "_c_run_times(scenario, n) -> [s]: n runs timed in C (the bench's baseline)"},
    {"status_name", py_status_name, METH_VARARGS,
     "status_name(code) -> (name, text) of a library status code"},
    {"batch_parallel", py_batch_parallel, METH_NOARGS,
     "Whether the library runs batches in parallel (OpenMP)."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module_def = {PyModuleDef_HEAD_INIT, "_atdrive",
                                        "The C extension of atdrive (see atdrive).", -1,
                                        module_methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__atdrive(void);
PyMODINIT_FUNC PyInit__atdrive(void)
{
    import_array();
    main_thread_ident = PyThread_get_thread_ident();
    if (PyType_Ready(&ScenarioType) < 0 || PyType_Ready(&CycleType) < 0 ||
        PyType_Ready(&StepperType) < 0) {
        return NULL;
    }
    PyObject *m = PyModule_Create(&module_def);
    if (m == NULL) {
        return NULL;
    }
    LibError = PyErr_NewExceptionWithDoc("atdrive._atdrive.LibError",
                                         "A library failure: args (status, message).", NULL,
                                         NULL);
    if (LibError == NULL || PyModule_AddObjectRef(m, "LibError", LibError) < 0 ||
        PyModule_AddObjectRef(m, "Scenario", (PyObject *)&ScenarioType) < 0 ||
        PyModule_AddObjectRef(m, "Cycle", (PyObject *)&CycleType) < 0 ||
        PyModule_AddObjectRef(m, "FixedStepper", (PyObject *)&StepperType) < 0 ||
        PyModule_AddStringConstant(m, "library_version", ATD_VERSION_STRING) < 0 ||
        PyModule_AddIntConstant(m, "ERR_INTERRUPTED", ATD_ERR_INTERRUPTED) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
