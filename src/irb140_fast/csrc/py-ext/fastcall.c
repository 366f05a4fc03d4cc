/* irb140_fast._fastcall: calls from Python into generated kernels at the C floor.
 *
 * A `Kernel` wraps the single-state and batch entry points of one generated kernel, given as
 * function addresses (from cffi), so one compiled module serves the prebuilt IRB 140 and every
 * cached user robot. A call whose arguments are all exact float64 ndarrays (native byte
 * order, aligned, C-contiguous) of shape (n,), or all (N, n) with one N, allocates the output
 * and calls C directly (~20 ns of checks instead of ~250 ns per cffi from_buffer). Anything
 * else, and any non-zero kernel status, goes to the Python `fallback` (the general path),
 * which converts or raises the documented errors: the fast path never decides an error
 * message itself, so both paths report the same thing.
 *
 * A `Step` does the same for the simulator's `irbf_sim_step_torque(sim, state, tau)`: an
 * exact float64 tau (n,) is copied into the Stepper's torque buffer and the period is run.
 *
 * Kernel signatures (see generated/<robot>/<robot>.h):
 *   int  f(const double* theta, const double* in1, ..., double* out)   0 ok, 1 input, 2 output
 *   long f_batch(long count, const double* theta, const double* in1, ..., double* out)
 *                                                                    0, or 1 + failed row
 * theta is the Robot's model vector: a Kernel holds a reference to that (read-only) ndarray
 * and passes its data to every call. The caller (irb140_fast._arrays) checks the cffi types
 * of the addresses and theta's length before building. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

#define MAX_IN 3
#define MAX_OUT_ND 3

typedef int (*single1)(const double*, const double*, double*);
typedef int (*single2)(const double*, const double*, const double*, double*);
typedef int (*single3)(const double*, const double*, const double*, const double*, double*);
typedef long (*batch1)(long, const double*, const double*, double*);
typedef long (*batch2)(long, const double*, const double*, const double*, double*);
typedef long (*batch3)(long, const double*, const double*, const double*, const double*,
                       double*);
typedef int (*step_fn)(const void*, void*, const double*);

/* Single states shorter than this many rows run with the GIL held: releasing and taking it
 * back costs about as much as a small kernel (measured: see the fastcall report). Batches
 * always release it, so threads run their C concurrently. */
#define RELEASE_SINGLE 0

/* A C address passed as a Python int (from cffi's `uintptr_t` cast): non-negative, non-zero. */
static int arg_address(PyObject* obj, const char* what, uintptr_t* out)
{
    if (!PyLong_Check(obj)) {
        PyErr_Format(PyExc_TypeError, "%s: expected an address (int), got %s", what,
                     Py_TYPE(obj)->tp_name);
        return -1;
    }
    unsigned long long v = PyLong_AsUnsignedLongLong(obj);  /* OverflowError if < 0 */
    if (v == (unsigned long long)-1 && PyErr_Occurred())
        return -1;
    if (v == 0 || (uintptr_t)v != v) {
        PyErr_Format(PyExc_ValueError, "%s: expected a valid non-NULL address, got %llu",
                     what, v);
        return -1;
    }
    *out = (uintptr_t)v;
    return 0;
}

/* The fast-path test: exact ndarray, float64 in native order, aligned and C-contiguous. */
static int plain_f64(PyObject* o)
{
    if (!PyArray_CheckExact(o))
        return 0;
    PyArrayObject* a = (PyArrayObject*)o;
    return PyArray_TYPE(a) == NPY_DOUBLE && PyArray_ISNOTSWAPPED(a)
           && PyArray_IS_C_CONTIGUOUS(a) && PyArray_ISALIGNED(a);
}

/* ----------------------------------------------------------------------------- Kernel */

typedef struct {
    PyObject_HEAD
    vectorcallfunc vectorcall;
    union { single1 f1; single2 f2; single3 f3; } single;
    union { batch1 f1; batch2 f2; batch3 f3; } batch;
    int nin;
    npy_intp n;
    int out_nd;
    npy_intp out_dims[MAX_OUT_ND];
    PyObject* fallback;  /* callable(*inputs) -> ndarray: the general path */
    PyObject* names;     /* tuple of the input names, for keyword arguments */
    PyObject* name;      /* str, for messages and repr */
    PyObject* other;     /* callable taking calls with more arguments than the inputs (a
                          * Robot method's options, e.g. frame=), or NULL */
    PyObject* theta;     /* the model vector (1-D float64 ndarray), owned */
    const double* th;    /* its data */
} Kernel;

/* Positional and keyword arguments in the order of k->names, or -1 with TypeError. */
static int bind(Kernel* k, PyObject* const* args, Py_ssize_t nargs, PyObject* kwnames,
                PyObject** in)
{
    Py_ssize_t nkw = kwnames ? PyTuple_GET_SIZE(kwnames) : 0;
    if (nargs + nkw != k->nin || nargs > k->nin) {
        PyErr_Format(PyExc_TypeError, "%U: expected %d array argument%s %R, got %zd",
                     k->name, k->nin, k->nin == 1 ? "" : "s", k->names, nargs + nkw);
        return -1;
    }
    for (int i = 0; i < k->nin; i++)
        in[i] = i < nargs ? args[i] : NULL;
    for (Py_ssize_t j = 0; j < nkw; j++) {
        PyObject* key = PyTuple_GET_ITEM(kwnames, j);
        int slot = -1;
        for (int i = 0; i < k->nin && slot < 0; i++) {
            int eq = PyUnicode_Compare(key, PyTuple_GET_ITEM(k->names, i));
            if (eq == -1 && PyErr_Occurred())
                return -1;
            if (eq == 0)
                slot = i;
        }
        if (slot < 0 || in[slot] != NULL) {
            PyErr_Format(PyExc_TypeError, "%U: %s keyword argument %R (arguments: %R)",
                         k->name, slot < 0 ? "unexpected" : "repeated", key, k->names);
            return -1;
        }
        in[slot] = args[nargs + j];
    }
    return 0;
}

/* Rows of the batch when every input is (rows, n) or -1 for single states (n,); -2 when the
 * inputs do not qualify for the fast path. */
static npy_intp fast_rows(const Kernel* k, PyObject* const* in)
{
    npy_intp rows = -2;
    for (int i = 0; i < k->nin; i++) {
        if (!plain_f64(in[i]))
            return -2;
        PyArrayObject* a = (PyArrayObject*)in[i];
        const npy_intp* d = PyArray_DIMS(a);
        npy_intp r;
        if (PyArray_NDIM(a) == 1 && d[0] == k->n)
            r = -1;
        else if (PyArray_NDIM(a) == 2 && d[1] == k->n)
            r = d[0];  /* npy_intp and long are both 64-bit on the LP64 targets we build */
        else
            return -2;
        if (i > 0 && r != rows)
            return -2;
        rows = r;
    }
    return rows;
}

static long run_kernel(const Kernel* k, npy_intp rows, const double* const* x, double* out)
{
    if (rows < 0) {
        switch (k->nin) {
        case 1: return k->single.f1(k->th, x[0], out);
        case 2: return k->single.f2(k->th, x[0], x[1], out);
        default: return k->single.f3(k->th, x[0], x[1], x[2], out);
        }
    }
    switch (k->nin) {
    case 1: return k->batch.f1((long)rows, k->th, x[0], out);
    case 2: return k->batch.f2((long)rows, k->th, x[0], x[1], out);
    default: return k->batch.f3((long)rows, k->th, x[0], x[1], x[2], out);
    }
}

static PyObject* general(const Kernel* k, PyObject* const* in)
{
    if (k->fallback == NULL) {  /* only after the GC cleared a cycle through this object */
        PyErr_SetString(PyExc_RuntimeError, "fastcall kernel used after being cleared");
        return NULL;
    }
    return PyObject_Vectorcall(k->fallback, in, (size_t)k->nin, NULL);
}

static PyObject* kernel_vectorcall(PyObject* self, PyObject* const* args, size_t nargsf,
                                   PyObject* kwnames)
{
    Kernel* k = (Kernel*)self;
    Py_ssize_t nargs = PyVectorcall_NARGS(nargsf);
    PyObject* in[MAX_IN];
    if (kwnames == NULL && nargs == k->nin) {
        for (int i = 0; i < k->nin; i++)
            in[i] = args[i];
    } else if (bind(k, args, nargs, kwnames, in) < 0) {
        Py_ssize_t given = nargs + (kwnames ? PyTuple_GET_SIZE(kwnames) : 0);
        if (k->other == NULL || k->other == Py_None || given <= k->nin
            || !PyErr_ExceptionMatches(PyExc_TypeError))
            return NULL;
        PyErr_Clear();  /* more arguments than inputs: the options' Python path takes it */
        return PyObject_Vectorcall(k->other, args, nargsf, kwnames);
    }
    npy_intp rows = fast_rows(k, in);
    if (rows == -2)
        return general(k, in);
    npy_intp dims[MAX_OUT_ND + 1];
    int nd = 0;
    if (rows >= 0)
        dims[nd++] = rows;
    for (int i = 0; i < k->out_nd; i++)
        dims[nd++] = k->out_dims[i];
    PyObject* out = PyArray_SimpleNew(nd, dims, NPY_DOUBLE);
    if (out == NULL || rows == 0)
        return out;
    const double* x[MAX_IN];
    for (int i = 0; i < k->nin; i++)
        x[i] = (const double*)PyArray_DATA((PyArrayObject*)in[i]);
    double* y = (double*)PyArray_DATA((PyArrayObject*)out);
    long status;
    if (rows < 0 && !RELEASE_SINGLE) {
        status = run_kernel(k, rows, x, y);
    } else {
        Py_BEGIN_ALLOW_THREADS
        status = run_kernel(k, rows, x, y);
        Py_END_ALLOW_THREADS
    }
    if (status == 0)
        return out;
    Py_DECREF(out);  /* non-finite input or result: the general path explains which */
    return general(k, in);
}

static int parse_dims(PyObject* shape, Kernel* k)
{
    PyObject* seq = PySequence_Tuple(shape);
    if (seq == NULL)
        return -1;
    Py_ssize_t nd = PyTuple_GET_SIZE(seq);
    if (nd < 1 || nd > MAX_OUT_ND) {
        PyErr_Format(PyExc_ValueError, "out_shape: expected 1 to %d dimensions, got %zd",
                     MAX_OUT_ND, nd);
        Py_DECREF(seq);
        return -1;
    }
    k->out_nd = (int)nd;
    for (Py_ssize_t i = 0; i < nd; i++) {
        Py_ssize_t d = PyNumber_AsSsize_t(PyTuple_GET_ITEM(seq, i), PyExc_OverflowError);
        if (d == -1 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
        if (d < 1) {
            PyErr_Format(PyExc_ValueError, "out_shape: expected positive sizes, got %R", seq);
            Py_DECREF(seq);
            return -1;
        }
        k->out_dims[i] = (npy_intp)d;
    }
    Py_DECREF(seq);
    return 0;
}

static PyObject* kernel_new(PyTypeObject* type, PyObject* args, PyObject* kwds)
{
    static char* kwlist[] = {"single", "batch", "names", "n", "out_shape", "fallback", "name",
                             "theta", NULL};
    PyObject *single, *batch, *names, *shape, *fallback, *name, *theta;
    Py_ssize_t n;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOO!nOOUO:Kernel", kwlist, &single, &batch,
                                     &PyTuple_Type, &names, &n, &shape, &fallback, &name,
                                     &theta))
        return NULL;
    if (!plain_f64(theta) || PyArray_NDIM((PyArrayObject*)theta) != 1
            || PyArray_DIM((PyArrayObject*)theta, 0) < 1) {
        PyErr_SetString(PyExc_TypeError, "theta: expected a non-empty 1-D float64 ndarray "
                                         "(aligned, C-contiguous, native byte order)");
        return NULL;
    }
    Py_ssize_t nin = PyTuple_GET_SIZE(names);
    if (nin < 1 || nin > MAX_IN) {
        PyErr_Format(PyExc_ValueError, "names: kernels take 1 to %d inputs, got %zd", MAX_IN,
                     nin);
        return NULL;
    }
    for (Py_ssize_t i = 0; i < nin; i++) {
        if (!PyUnicode_Check(PyTuple_GET_ITEM(names, i))) {
            PyErr_SetString(PyExc_TypeError, "names: expected a tuple of str");
            return NULL;
        }
    }
    if (n < 1) {
        PyErr_Format(PyExc_ValueError, "n: expected a positive input length, got %zd", n);
        return NULL;
    }
    if (!PyCallable_Check(fallback)) {
        PyErr_SetString(PyExc_TypeError, "fallback: expected a callable");
        return NULL;
    }
    uintptr_t fs = 0, fb = 0;
    if (arg_address(single, "single", &fs) < 0 || arg_address(batch, "batch", &fb) < 0)
        return NULL;
    Kernel* k = (Kernel*)type->tp_alloc(type, 0);
    if (k == NULL)
        return NULL;
    if (parse_dims(shape, k) < 0) {
        Py_DECREF(k);
        return NULL;
    }
    k->vectorcall = kernel_vectorcall;
    k->nin = (int)nin;
    k->n = (npy_intp)n;
    /* One conversion per signature: the union member matching nin is the only one called. */
    switch (k->nin) {
    case 1: k->single.f1 = (single1)fs; k->batch.f1 = (batch1)fb; break;
    case 2: k->single.f2 = (single2)fs; k->batch.f2 = (batch2)fb; break;
    default: k->single.f3 = (single3)fs; k->batch.f3 = (batch3)fb; break;
    }
    Py_INCREF(fallback);
    k->fallback = fallback;
    Py_INCREF(names);
    k->names = names;
    Py_INCREF(name);
    k->name = name;
    Py_INCREF(theta);
    k->theta = theta;
    k->th = (const double*)PyArray_DATA((PyArrayObject*)theta);
    return (PyObject*)k;
}

static int kernel_traverse(PyObject* self, visitproc visit, void* arg)
{
    Kernel* k = (Kernel*)self;
    Py_VISIT(k->fallback);
    Py_VISIT(k->other);
    return 0;
}

static int kernel_clear(PyObject* self)
{
    Kernel* k = (Kernel*)self;
    Py_CLEAR(k->fallback);
    Py_CLEAR(k->other);
    return 0;
}

static void kernel_dealloc(PyObject* self)
{
    Kernel* k = (Kernel*)self;
    PyObject_GC_UnTrack(self);
    Py_CLEAR(k->fallback);
    Py_CLEAR(k->names);
    Py_CLEAR(k->name);
    Py_CLEAR(k->other);
    Py_CLEAR(k->theta);
    Py_TYPE(self)->tp_free(self);
}

static PyObject* kernel_repr(PyObject* self)
{
    Kernel* k = (Kernel*)self;
    return PyUnicode_FromFormat("<fastcall kernel %U%R, n=%zd>", k->name, k->names,
                                (Py_ssize_t)k->n);
}

static PyObject* kernel_out_shape(PyObject* self, void* closure)
{
    (void)closure;
    Kernel* k = (Kernel*)self;
    PyObject* t = PyTuple_New(k->out_nd);
    if (t == NULL)
        return NULL;
    for (int i = 0; i < k->out_nd; i++) {
        PyObject* d = PyLong_FromSsize_t((Py_ssize_t)k->out_dims[i]);
        if (d == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, d);
    }
    return t;
}

static PyMemberDef kernel_members[] = {
    {"__vectorcalloffset__", T_PYSSIZET, offsetof(Kernel, vectorcall), READONLY, NULL},
    {"names", T_OBJECT, offsetof(Kernel, names), READONLY, "input names"},
    {"name", T_OBJECT, offsetof(Kernel, name), READONLY, "name used in messages"},
    {"fallback", T_OBJECT, offsetof(Kernel, fallback), READONLY, "the general path"},
    {"other", T_OBJECT, offsetof(Kernel, other), 0,
     "callable given the calls with more arguments than the inputs, or None (TypeError)"},
    {"n", T_PYSSIZET, offsetof(Kernel, n), READONLY, "length of each input row"},
    {"theta", T_OBJECT, offsetof(Kernel, theta), READONLY, "the model vector it runs on"},
    {NULL, 0, 0, 0, NULL},
};

static PyGetSetDef kernel_getset[] = {
    {"out_shape", kernel_out_shape, NULL, "output shape of one state", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject KernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "irb140_fast._fastcall.Kernel",
    .tp_doc = PyDoc_STR(
        "Kernel(single, batch, names, n, out_shape, fallback, name, theta): a generated kernel\n"
        "called with float64 arrays of shape (n,) or (N, n), one per name; returns\n"
        "out_shape or (N,) + out_shape. single/batch are C function addresses."),
    .tp_basicsize = sizeof(Kernel),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC | Py_TPFLAGS_HAVE_VECTORCALL,
    .tp_new = kernel_new,
    .tp_dealloc = kernel_dealloc,
    .tp_traverse = kernel_traverse,
    .tp_clear = kernel_clear,
    .tp_call = PyVectorcall_Call,
    .tp_vectorcall_offset = offsetof(Kernel, vectorcall),
    .tp_repr = kernel_repr,
    .tp_members = kernel_members,
    .tp_getset = kernel_getset,
};

/* ------------------------------------------------------------------------------- Step */

typedef struct {
    PyObject_HEAD
    vectorcallfunc vectorcall;
    step_fn fn;
    const void* sim;
    void* state;
    PyArrayObject* buffer;  /* the Stepper's tau (n,), float64, contiguous, writeable */
    PyObject* result;       /* returned after a successful period (the live q view) */
    PyObject* general;      /* callable(tau): the Python path for every other input */
    PyObject* on_status;    /* callable(status): raises the error of a failed period */
    PyObject* keep;         /* whatever owns sim and state (kept alive) */
    char release;           /* release the GIL during the period (long periods only) */
} Step;

static PyObject* step_vectorcall(PyObject* self, PyObject* const* args, size_t nargsf,
                                 PyObject* kwnames)
{
    Step* s = (Step*)self;
    if (s->general == NULL || s->on_status == NULL) {  /* cleared by the GC (a dead cycle) */
        PyErr_SetString(PyExc_RuntimeError, "fastcall step used after being cleared");
        return NULL;
    }
    Py_ssize_t nargs = PyVectorcall_NARGS(nargsf);
    if (nargs != 1 || kwnames != NULL)  /* the Python signature raises its own TypeError */
        return PyObject_Vectorcall(s->general, args, nargsf, kwnames);
    PyObject* tau = args[0];
    npy_intp n = PyArray_DIM(s->buffer, 0);
    if (!plain_f64(tau) || PyArray_NDIM((PyArrayObject*)tau) != 1
            || PyArray_DIM((PyArrayObject*)tau, 0) != n)
        return PyObject_Vectorcall(s->general, args, 1, NULL);
    double* buf = (double*)PyArray_DATA(s->buffer);
    memcpy(buf, PyArray_DATA((PyArrayObject*)tau), (size_t)n * sizeof(double));
    int status;
    if (s->release) {
        Py_BEGIN_ALLOW_THREADS
        status = s->fn(s->sim, s->state, buf);
        Py_END_ALLOW_THREADS
    } else {  /* a ~1 µs period: releasing and retaking the GIL would add ~0.1 µs to it */
        status = s->fn(s->sim, s->state, buf);
    }
    if (status == 0) {
        Py_INCREF(s->result);
        return s->result;
    }
    PyObject* st = PyLong_FromLong(status);
    if (st == NULL)
        return NULL;
    PyObject* r = PyObject_CallOneArg(s->on_status, st);
    Py_DECREF(st);
    return r;
}

static PyObject* step_new(PyTypeObject* type, PyObject* args, PyObject* kwds)
{
    static char* kwlist[] = {"fn", "sim", "state", "buffer", "result", "general", "on_status",
                             "keep", "release", NULL};
    PyObject *fn, *sim, *state, *buffer, *result, *general, *on_status, *keep;
    int release = 1;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOOO!OOOO|p:Step", kwlist, &fn, &sim,
                                     &state, &PyArray_Type, &buffer, &result, &general,
                                     &on_status, &keep, &release))
        return NULL;
    PyArrayObject* b = (PyArrayObject*)buffer;
    if (!plain_f64(buffer) || PyArray_NDIM(b) != 1 || PyArray_DIM(b, 0) < 1
            || !PyArray_ISWRITEABLE(b)) {
        PyErr_SetString(PyExc_ValueError,
                        "buffer: expected a writeable, contiguous float64 array of shape (n,)");
        return NULL;
    }
    if (!PyCallable_Check(general) || !PyCallable_Check(on_status)) {
        PyErr_SetString(PyExc_TypeError, "general, on_status: expected callables");
        return NULL;
    }
    uintptr_t f = 0, p_sim = 0, p_state = 0;
    if (arg_address(fn, "fn", &f) < 0 || arg_address(sim, "sim", &p_sim) < 0
            || arg_address(state, "state", &p_state) < 0)
        return NULL;
    Step* s = (Step*)type->tp_alloc(type, 0);
    if (s == NULL)
        return NULL;
    s->vectorcall = step_vectorcall;
    s->fn = (step_fn)f;
    s->sim = (const void*)p_sim;
    s->state = (void*)p_state;
    PyObject* refs[] = {buffer, result, general, on_status, keep};
    for (size_t i = 0; i < sizeof refs / sizeof refs[0]; i++)
        Py_INCREF(refs[i]);
    s->buffer = b;
    s->result = result;
    s->general = general;
    s->on_status = on_status;
    s->keep = keep;
    s->release = (char)(release != 0);
    return (PyObject*)s;
}

static int step_traverse(PyObject* self, visitproc visit, void* arg)
{
    Step* s = (Step*)self;
    Py_VISIT(s->result);
    Py_VISIT(s->general);
    Py_VISIT(s->on_status);
    Py_VISIT(s->keep);
    return 0;
}

static int step_clear(PyObject* self)
{
    Step* s = (Step*)self;
    Py_CLEAR(s->result);
    Py_CLEAR(s->general);
    Py_CLEAR(s->on_status);
    return 0;  /* buffer and keep stay until dealloc: C may still point into them */
}

static void step_dealloc(PyObject* self)
{
    Step* s = (Step*)self;
    PyObject_GC_UnTrack(self);
    step_clear(self);
    Py_CLEAR(s->keep);
    Py_CLEAR(s->buffer);
    Py_TYPE(self)->tp_free(self);
}

static PyMemberDef step_members[] = {
    {"__vectorcalloffset__", T_PYSSIZET, offsetof(Step, vectorcall), READONLY, NULL},
    {"release", T_BOOL, offsetof(Step, release), READONLY,
     "whether a period runs with the GIL released"},
    {NULL, 0, 0, 0, NULL},
};

static PyTypeObject StepType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "irb140_fast._fastcall.Step",
    .tp_doc = PyDoc_STR(
        "Step(fn, sim, state, buffer, result, general, on_status, keep, release=True):\n"
        "step(tau) copies an exact float64 tau (n,) into buffer and runs fn(sim, state,\n"
        "buffer) (C addresses), with the GIL released if release; returns result, or\n"
        "on_status(status) when it fails; other inputs go to general."),
    .tp_basicsize = sizeof(Step),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC | Py_TPFLAGS_HAVE_VECTORCALL,
    .tp_new = step_new,
    .tp_dealloc = step_dealloc,
    .tp_traverse = step_traverse,
    .tp_clear = step_clear,
    .tp_call = PyVectorcall_Call,
    .tp_vectorcall_offset = offsetof(Step, vectorcall),
    .tp_members = step_members,
};

/* ----------------------------------------------------------------------------- module */

static struct PyModuleDef fastcall_module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "irb140_fast._fastcall",
    .m_doc = PyDoc_STR("Direct calls of generated kernels from Python (see fastcall.c)."),
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__fastcall(void)
{
    import_array();
    if (PyType_Ready(&KernelType) < 0 || PyType_Ready(&StepType) < 0)
        return NULL;
    PyObject* m = PyModule_Create(&fastcall_module);
    if (m == NULL)
        return NULL;
    if (PyModule_AddObjectRef(m, "Kernel", (PyObject*)&KernelType) < 0
            || PyModule_AddObjectRef(m, "Step", (PyObject*)&StepType) < 0
            || PyModule_AddIntConstant(m, "RELEASE_SINGLE", RELEASE_SINGLE) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
