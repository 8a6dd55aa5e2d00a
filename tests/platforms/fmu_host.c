/* fmu_host: a small FMI 2.0 Co-Simulation host in plain C, for the platform tests.
 *
 * The same source builds natively on Linux (dlopen) and with mingw-w64 for Windows
 * (LoadLibrary/GetProcAddress, run under wine), so both binaries of an FMU can be driven by
 * the same master and their results compared bit for bit (tests/test_platforms.py).
 *
 *   fmu_host cosim PLANT_DIR CONTROLLER_DIR STOP STEP OUT.csv
 *   fmu_host lifecycle PLANT_DIR CONTROLLER_DIR
 *
 * PLANT_DIR and CONTROLLER_DIR are unzipped FMUs (WebPlant.fmu, TensionController.fmu). The
 * host reads each modelDescription.xml (modelIdentifier, GUID, value references and start
 * values, looked up by name; nothing is numbered here), loads
 * binaries/<win64|linux64>/<modelIdentifier>.<dll|so>, couples the two as INTERFACE.md says and
 * writes "time,tension" at every communication point from 0 to STOP (%.17g, so the numbers
 * round-trip exactly).
 *
 * "lifecycle" drives both FMUs through a whole life cycle (instantiate, initialize, 1000 coupled
 * steps, FMU states got, set, serialized, deserialized and freed, reset and a second run, the
 * error paths a host can hit, terminate, free) and checks every status; it exits 0 only if each
 * call returned what FMI 2.0 says it must (tests/test_valgrind.py runs it under valgrind).
 *
 * Further modes are added as entries of `modes` in main(); the loading, XML and FMU helpers
 * below do not depend on the mode.
 *
 * The FMI 2.0 types are declared here (the ABI of fmi2TypesPlatform.h / fmi2FunctionTypes.h
 * for the "default" types platform) so that the host needs no header from elsewhere.
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
typedef HMODULE lib_t;
#define PLATFORM "win64"
#define LIB_EXT ".dll"
#define SEP "\\"
static lib_t lib_open(const char *path) { return LoadLibraryA(path); }
static void *lib_sym(lib_t lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static void lib_close(lib_t lib) { FreeLibrary(lib); }
static void lib_error(char *buf, size_t n) { snprintf(buf, n, "Windows error %lu", (unsigned long)GetLastError()); }
#else
#include <dlfcn.h>
typedef void *lib_t;
#define PLATFORM "linux64"
#define LIB_EXT ".so"
#define SEP "/"
static lib_t lib_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *lib_sym(lib_t lib, const char *name) { return dlsym(lib, name); }
static void lib_close(lib_t lib) { dlclose(lib); }
static void lib_error(char *buf, size_t n) {
    const char *e = dlerror();
    snprintf(buf, n, "%s", e ? e : "unknown dlopen error");
}
#endif

/* ---- FMI 2.0 types ---------------------------------------------------------------------- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate_t)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                       fmi2Boolean, fmi2Boolean);
typedef void (*FreeInstance_t)(fmi2Component);
typedef fmi2Status (*SetupExperiment_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*Component_t)(fmi2Component);
typedef fmi2Status (*GetReal_t)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*SetReal_t)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
typedef fmi2Status (*DoStep_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef void *fmi2FMUstate;
typedef char fmi2Byte;
typedef fmi2Status (*GetFMUstate_t)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SetFMUstate_t)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*FreeFMUstate_t)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SerializedFMUstateSize_t)(fmi2Component, fmi2FMUstate, size_t *);
typedef fmi2Status (*SerializeFMUstate_t)(fmi2Component, fmi2FMUstate, fmi2Byte *, size_t);
typedef fmi2Status (*DeSerializeFMUstate_t)(fmi2Component, const fmi2Byte *, size_t, fmi2FMUstate *);

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    va_list ap;
    fprintf(stderr, "[%s %s %d] ", instance ? instance : "?", category ? category : "?", (int)status);
    va_start(ap, message);
    vfprintf(stderr, message ? message : "", ap);
    va_end(ap);
    fputc('\n', stderr);
}

static void die(const char *fmt, ...) {
    va_list ap;
    fputs("fmu_host: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    exit(1);
}

/* ---- minimal modelDescription.xml reading ------------------------------------------------
 * Enough for the descriptions this project generates: attributes are double-quoted, text in
 * attribute values is escaped (so a `"` never appears inside one). */

static char *dup(const char *s) {
    char *d = malloc(strlen(s) + 1);
    if (!d) die("out of memory");
    return strcpy(d, s);
}

static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) die("cannot open %s: %s", path, strerror(errno));
    if (fseek(f, 0, SEEK_END) != 0) die("cannot seek %s", path);
    long n = ftell(f);
    if (n < 0) die("cannot size %s", path);
    rewind(f);
    char *buf = malloc((size_t)n + 1);
    if (!buf) die("out of memory");
    if (fread(buf, 1, (size_t)n, f) != (size_t)n) die("cannot read %s", path);
    buf[n] = '\0';
    fclose(f);
    return buf;
}

/* The value of attribute `name` in the tag that starts at `tag` (up to its '>'), malloc'ed;
 * NULL if absent. `name` is matched with a leading space, so "name" does not match "modelName". */
static char *attr(const char *tag, const char *name) {
    const char *end = strchr(tag, '>');
    char key[64];
    snprintf(key, sizeof key, " %s=\"", name);
    const char *p = strstr(tag, key);
    if (!p || (end && p > end)) return NULL;
    p += strlen(key);
    const char *q = strchr(p, '"');
    if (!q) return NULL;
    char *v = malloc((size_t)(q - p) + 1);
    if (!v) die("out of memory");
    memcpy(v, p, (size_t)(q - p));
    v[q - p] = '\0';
    return v;
}

typedef struct {
    char *name;
    fmi2ValueReference vr;
    char *start; /* NULL if none */
} Var;

typedef struct {
    char *dir;
    char *identifier;
    char *guid;
    Var *vars;
    size_t n_vars;
} Description;

static void read_description(Description *d, const char *dir) {
    char path[4096];
    snprintf(path, sizeof path, "%s%smodelDescription.xml", dir, SEP);
    char *xml = read_file(path);
    memset(d, 0, sizeof *d);
    d->dir = dup(dir);
    const char *root = strstr(xml, "<fmiModelDescription");
    const char *cs = strstr(xml, "<CoSimulation");
    if (!root || !cs) die("%s: not an FMI 2.0 Co-Simulation description", path);
    d->guid = attr(root, "guid");
    d->identifier = attr(cs, "modelIdentifier");
    if (!d->guid || !d->identifier) die("%s: no guid or modelIdentifier", path);
    for (const char *p = strstr(xml, "<ScalarVariable"); p; p = strstr(p + 1, "<ScalarVariable")) {
        d->vars = realloc(d->vars, (d->n_vars + 1) * sizeof *d->vars);
        if (!d->vars) die("out of memory");
        Var *v = &d->vars[d->n_vars++];
        v->name = attr(p, "name");
        char *vr = attr(p, "valueReference");
        if (!v->name || !vr) die("%s: a ScalarVariable without name or valueReference", path);
        v->vr = (fmi2ValueReference)strtoul(vr, NULL, 10);
        free(vr);
        /* the type element is the first child: <Real .../>, <Integer .../>, ... */
        const char *child = strchr(p, '>');
        const char *type = child ? strchr(child, '<') : NULL;
        v->start = type ? attr(type, "start") : NULL;
    }
    free(xml);
}

static void free_description(Description *d) {
    for (size_t i = 0; i < d->n_vars; i++) {
        free(d->vars[i].name);
        free(d->vars[i].start);
    }
    free(d->vars);
    free(d->dir);
    free(d->identifier);
    free(d->guid);
    memset(d, 0, sizeof *d);
}

static const Var *var(const Description *d, const char *name) {
    for (size_t i = 0; i < d->n_vars; i++)
        if (strcmp(d->vars[i].name, name) == 0) return &d->vars[i];
    die("%s has no variable %s", d->identifier, name);
    return NULL;
}

static fmi2ValueReference vr(const Description *d, const char *name) { return var(d, name)->vr; }

static double start_real(const Description *d, const char *name) {
    const Var *v = var(d, name);
    if (!v->start) die("%s.%s has no start value", d->identifier, name);
    return strtod(v->start, NULL);
}

/* ---- one loaded FMU instance ------------------------------------------------------------ */
typedef struct {
    Description md;
    lib_t lib;
    fmi2Component c;
    Instantiate_t instantiate;
    FreeInstance_t free_instance;
    SetupExperiment_t setup_experiment;
    Component_t enter_init, exit_init, terminate;
    GetReal_t get_real;
    SetReal_t set_real;
    DoStep_t do_step;
    Component_t reset;
    GetFMUstate_t get_state;
    SetFMUstate_t set_state;
    FreeFMUstate_t free_state;
    SerializedFMUstateSize_t state_size;
    SerializeFMUstate_t serialize;
    DeSerializeFMUstate_t deserialize;
} Fmu;

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void *need(Fmu *f, const char *name) {
    void *p = lib_sym(f->lib, name);
    if (!p) die("%s: no %s", f->md.identifier, name);
    return p;
}

static void fmu_load(Fmu *f, const char *dir) {
    memset(f, 0, sizeof *f);
    read_description(&f->md, dir);
    char path[4096], err[512];
    snprintf(path, sizeof path, "%s%sbinaries%s" PLATFORM "%s%s" LIB_EXT, dir, SEP, SEP, SEP, f->md.identifier);
    f->lib = lib_open(path);
    if (!f->lib) {
        lib_error(err, sizeof err);
        die("cannot load %s: %s", path, err);
    }
    f->instantiate = (Instantiate_t)need(f, "fmi2Instantiate");
    f->free_instance = (FreeInstance_t)need(f, "fmi2FreeInstance");
    f->setup_experiment = (SetupExperiment_t)need(f, "fmi2SetupExperiment");
    f->enter_init = (Component_t)need(f, "fmi2EnterInitializationMode");
    f->exit_init = (Component_t)need(f, "fmi2ExitInitializationMode");
    f->terminate = (Component_t)need(f, "fmi2Terminate");
    f->get_real = (GetReal_t)need(f, "fmi2GetReal");
    f->set_real = (SetReal_t)need(f, "fmi2SetReal");
    f->do_step = (DoStep_t)need(f, "fmi2DoStep");
    f->reset = (Component_t)need(f, "fmi2Reset");
    f->get_state = (GetFMUstate_t)need(f, "fmi2GetFMUstate");
    f->set_state = (SetFMUstate_t)need(f, "fmi2SetFMUstate");
    f->free_state = (FreeFMUstate_t)need(f, "fmi2FreeFMUstate");
    f->state_size = (SerializedFMUstateSize_t)need(f, "fmi2SerializedFMUstateSize");
    f->serialize = (SerializeFMUstate_t)need(f, "fmi2SerializeFMUstate");
    f->deserialize = (DeSerializeFMUstate_t)need(f, "fmi2DeSerializeFMUstate");
}

static void check(const Fmu *f, const char *what, fmi2Status s) {
    if (s != fmi2OK) die("%s: %s returned status %d", f->md.identifier, what, (int)s);
}

static void fmu_instantiate(Fmu *f, const char *instance_name) {
    /* The resource location is an URI; these FMUs have no resources and ignore it. */
    f->c = f->instantiate(instance_name, fmi2CoSimulation, f->md.guid, "file:///", &callbacks, 0, 0);
    if (!f->c) die("%s: fmi2Instantiate refused GUID %s", f->md.identifier, f->md.guid);
}

static void fmu_free(Fmu *f) {
    if (f->c) f->free_instance(f->c);
    f->c = NULL;
    if (f->lib) lib_close(f->lib);
    f->lib = NULL;
    free_description(&f->md);
}

static double get(const Fmu *f, fmi2ValueReference r) {
    double x = NAN;
    check(f, "fmi2GetReal", f->get_real(f->c, &r, 1, &x));
    return x;
}

static void set(const Fmu *f, fmi2ValueReference r, double x) { check(f, "fmi2SetReal", f->set_real(f->c, &r, 1, &x)); }

/* ---- mode "cosim": the coupled start-up ------------------------------------------------- */

/* INTERFACE.md: plant outputs -> controller inputs (tension -> tension_meas). */
static const char *const PLANT_TO_CONTROLLER[][2] = {
    {"omega_u", "omega_u"}, {"omega_r", "omega_r"}, {"theta_u", "theta_u"},
    {"theta_r", "theta_r"}, {"tension", "tension_meas"},
};
/* controller outputs -> plant inputs */
static const char *const CONTROLLER_TO_PLANT[][2] = {{"u_u", "u_u"}, {"u_r", "u_r"}};
#define N_P2C (sizeof PLANT_TO_CONTROLLER / sizeof PLANT_TO_CONTROLLER[0])
#define N_C2P (sizeof CONTROLLER_TO_PLANT / sizeof CONTROLLER_TO_PLANT[0])

typedef struct {
    fmi2ValueReference from[N_P2C > N_C2P ? N_P2C : N_C2P], to[N_P2C > N_C2P ? N_P2C : N_C2P];
    size_t n;
} Links;

static void links(Links *l, const Fmu *from, const Fmu *to, const char *const (*names)[2], size_t n) {
    l->n = n;
    for (size_t i = 0; i < n; i++) {
        l->from[i] = vr(&from->md, names[i][0]);
        l->to[i] = vr(&to->md, names[i][1]);
    }
}

static void propagate(const Links *l, const Fmu *from, const Fmu *to) {
    double v[N_P2C > N_C2P ? N_P2C : N_C2P];
    check(from, "fmi2GetReal", from->get_real(from->c, l->from, l->n, v));
    check(to, "fmi2SetReal", to->set_real(to->c, l->to, l->n, v));
}

static int mode_cosim(int argc, char **argv) {
    if (argc != 5) die("usage: fmu_host cosim PLANT_DIR CONTROLLER_DIR STOP STEP OUT.csv");
    const double stop = strtod(argv[2], NULL), h = strtod(argv[3], NULL);
    const long n_steps = lround(stop / h);
    if (!(h > 0) || n_steps < 1 || fabs(n_steps * h - stop) > 1e-9 * stop) die("STOP must be a multiple of STEP");
    FILE *out = fopen(argv[4], "wb"); /* "b": the same bytes on both platforms */
    if (!out) die("cannot write %s: %s", argv[4], strerror(errno));

    Fmu plant, controller;
    fmu_load(&plant, argv[0]);
    fmu_load(&controller, argv[1]);
    Links p2c, c2p;
    links(&p2c, &plant, &controller, PLANT_TO_CONTROLLER, N_P2C);
    links(&c2p, &controller, &plant, CONTROLLER_TO_PLANT, N_C2P);
    const fmi2ValueReference tension = vr(&plant.md, "tension");

    fmu_instantiate(&plant, "plant");
    fmu_instantiate(&controller, "controller");
    check(&plant, "fmi2SetupExperiment", plant.setup_experiment(plant.c, 0, 0.0, 0.0, 1, stop));
    check(&controller, "fmi2SetupExperiment", controller.setup_experiment(controller.c, 0, 0.0, 0.0, 1, stop));

    /* Case 4 start-up (MODEL.md §5): the controller's defaults are Case 4; the web starts at
     * rest with t(0) = t_ref + (C_su - C_hat)/R_u0, the unwind on the verge of slip under the
     * controller's bumpless u_u(0). All four from the descriptions' start values. */
    const double t_ref = start_real(&controller.md, "tension_ref");
    const double tension_0 =
        t_ref + (start_real(&plant.md, "C_su") - start_real(&controller.md, "C_hat")) / start_real(&plant.md, "R_u0");
    set(&plant, vr(&plant.md, "tension_0"), tension_0);
    set(&controller, vr(&controller.md, "tension_meas"), tension_0);

    check(&plant, "fmi2EnterInitializationMode", plant.enter_init(plant.c));
    check(&controller, "fmi2EnterInitializationMode", controller.enter_init(controller.c));
    propagate(&p2c, &plant, &controller);
    propagate(&c2p, &controller, &plant);
    check(&plant, "fmi2ExitInitializationMode", plant.exit_init(plant.c));
    check(&controller, "fmi2ExitInitializationMode", controller.exit_init(controller.c));

    fprintf(out, "time,tension\n");
    for (long k = 0;; k++) {
        const double t = k * h;
        fprintf(out, "%.17g,%.17g\n", t, get(&plant, tension));
        if (k == n_steps) break;
        /* plant first: its outputs do not depend directly on its inputs */
        propagate(&p2c, &plant, &controller);
        propagate(&c2p, &controller, &plant);
        check(&plant, "fmi2DoStep", plant.do_step(plant.c, t, h, 1));
        check(&controller, "fmi2DoStep", controller.do_step(controller.c, t, h, 1));
    }
    check(&plant, "fmi2Terminate", plant.terminate(plant.c));
    check(&controller, "fmi2Terminate", controller.terminate(controller.c));
    fmu_free(&controller);
    fmu_free(&plant);
    if (fclose(out) != 0) die("cannot write %s", argv[4]);
    return 0;
}

/* ---- mode "lifecycle": every stage of an instance's life, error paths included ------------ */

/* A call must return `want`; the first that does not ends the run with status 1. */
static void expect(const Fmu *f, const char *what, fmi2Status got, fmi2Status want) {
    if (got != want) die("%s: %s returned %d, expected %d", f->md.identifier, what, (int)got, (int)want);
}

/* Instantiate, set the Case 4 start (as mode cosim), initialize with the values propagated. */
static void start_pair(Fmu *plant, Fmu *controller, const Links *p2c, const Links *c2p, double stop) {
    check(plant, "fmi2SetupExperiment", plant->setup_experiment(plant->c, 0, 0.0, 0.0, 1, stop));
    check(controller, "fmi2SetupExperiment", controller->setup_experiment(controller->c, 0, 0.0, 0.0, 1, stop));
    const double t_ref = start_real(&controller->md, "tension_ref");
    const double tension_0 = t_ref + (start_real(&plant->md, "C_su") - start_real(&controller->md, "C_hat")) /
                                         start_real(&plant->md, "R_u0");
    set(plant, vr(&plant->md, "tension_0"), tension_0);
    set(controller, vr(&controller->md, "tension_meas"), tension_0);
    check(plant, "fmi2EnterInitializationMode", plant->enter_init(plant->c));
    check(controller, "fmi2EnterInitializationMode", controller->enter_init(controller->c));
    propagate(p2c, plant, controller);
    propagate(c2p, controller, plant);
    check(plant, "fmi2ExitInitializationMode", plant->exit_init(plant->c));
    check(controller, "fmi2ExitInitializationMode", controller->exit_init(controller->c));
}

/* n coupled steps of h from t0; returns the plant's tension at the end. */
static double steps(Fmu *plant, Fmu *controller, const Links *p2c, const Links *c2p, double t0, double h, long n) {
    for (long k = 0; k < n; k++) {
        const double t = t0 + k * h;
        propagate(p2c, plant, controller);
        propagate(c2p, controller, plant);
        check(plant, "fmi2DoStep", plant->do_step(plant->c, t, h, 1));
        check(controller, "fmi2DoStep", controller->do_step(controller->c, t, h, 1));
    }
    return get(plant, vr(&plant->md, "tension"));
}

/* Serialize the state `s` of `f` into a fresh buffer (the caller frees it). */
static fmi2Byte *serialize(const Fmu *f, fmi2FMUstate s, size_t *n) {
    check(f, "fmi2SerializedFMUstateSize", f->state_size(f->c, s, n));
    fmi2Byte *buf = malloc(*n);
    if (!buf) die("out of memory");
    check(f, "fmi2SerializeFMUstate", f->serialize(f->c, s, buf, *n));
    return buf;
}

static int mode_lifecycle(int argc, char **argv) {
    if (argc != 2) die("usage: fmu_host lifecycle PLANT_DIR CONTROLLER_DIR");
    const double h = 1e-3, stop = 10.0;
    Fmu plant, controller;
    fmu_load(&plant, argv[0]);
    fmu_load(&controller, argv[1]);
    Links p2c, c2p;
    links(&p2c, &plant, &controller, PLANT_TO_CONTROLLER, N_P2C);
    links(&c2p, &controller, &plant, CONTROLLER_TO_PLANT, N_C2P);
    Fmu *both[2] = {&plant, &controller};

    /* refused instantiations: a wrong GUID, the wrong FMU type (NULL, no instance) */
    if (plant.instantiate("x", fmi2CoSimulation, "{not-the-guid}", "file:///", &callbacks, 0, 0))
        die("WebPlant: a wrong GUID was accepted");
    if (controller.instantiate("x", fmi2ModelExchange, controller.md.guid, "file:///", &callbacks, 0, 0))
        die("TensionController: fmi2ModelExchange was accepted");

    fmu_instantiate(&plant, "plant");
    fmu_instantiate(&controller, "controller");
    /* wrong state: a step before initialization */
    for (int i = 0; i < 2; i++) expect(both[i], "fmi2DoStep before init", both[i]->do_step(both[i]->c, 0, h, 1), fmi2Error);
    start_pair(&plant, &controller, &p2c, &c2p, stop);

    /* 500 steps, save the states (and serialize them), 500 more: the reference */
    steps(&plant, &controller, &p2c, &c2p, 0.0, h, 500);
    fmi2FMUstate saved[2] = {NULL, NULL};
    fmi2Byte *bytes[2];
    size_t size[2];
    for (int i = 0; i < 2; i++) {
        check(both[i], "fmi2GetFMUstate", both[i]->get_state(both[i]->c, &saved[i]));
        bytes[i] = serialize(both[i], saved[i], &size[i]);
    }
    const double reference = steps(&plant, &controller, &p2c, &c2p, 0.5, h, 500);

    /* error paths in StepComplete: each refused, the instance unchanged */
    const fmi2ValueReference bad = 99999, u_u = vr(&plant.md, "u_u");
    double x = NAN;
    expect(&plant, "fmi2GetReal(unknown vr)", plant.get_real(plant.c, &bad, 1, &x), fmi2Error);
    expect(&plant, "fmi2SetReal(NaN)", plant.set_real(plant.c, &u_u, 1, &x), fmi2Error);
    expect(&plant, "fmi2GetReal(NULL)", plant.get_real(plant.c, &u_u, 1, NULL), fmi2Error);
    expect(&plant, "fmi2DoStep(wrong time)", plant.do_step(plant.c, 0.25, h, 1), fmi2Error);
    expect(&plant, "fmi2DoStep(h < 0)", plant.do_step(plant.c, 1.0, -h, 1), fmi2Error);
    expect(&controller, "fmi2DoStep(past stopTime)", controller.do_step(controller.c, 1.0, 100.0, 1), fmi2Error);
    expect(&plant, "fmi2SetFMUstate(other FMU's)", plant.set_state(plant.c, saved[1]), fmi2Error);
    fmi2FMUstate foreign = NULL;
    expect(&plant, "fmi2DeSerializeFMUstate(other FMU's)",
           plant.deserialize(plant.c, bytes[1], size[1], &foreign), fmi2Error);
    bytes[0][size[0] / 2] ^= 0x5a; /* a corrupted buffer */
    expect(&plant, "fmi2DeSerializeFMUstate(corrupt)", plant.deserialize(plant.c, bytes[0], size[0], &foreign),
           fmi2Error);
    bytes[0][size[0] / 2] ^= 0x5a;

    /* back to 0.5 s from the saved states, then from their serialized copies: both replay */
    for (int i = 0; i < 2; i++) check(both[i], "fmi2SetFMUstate", both[i]->set_state(both[i]->c, saved[i]));
    if (steps(&plant, &controller, &p2c, &c2p, 0.5, h, 500) != reference) die("the restored state did not replay");
    fmi2FMUstate restored[2] = {NULL, NULL};
    for (int i = 0; i < 2; i++) {
        check(both[i], "fmi2DeSerializeFMUstate", both[i]->deserialize(both[i]->c, bytes[i], size[i], &restored[i]));
        check(both[i], "fmi2SetFMUstate", both[i]->set_state(both[i]->c, restored[i]));
    }
    if (steps(&plant, &controller, &p2c, &c2p, 0.5, h, 500) != reference)
        die("the deserialized state did not replay");
    for (int i = 0; i < 2; i++) {
        check(both[i], "fmi2FreeFMUstate", both[i]->free_state(both[i]->c, &saved[i]));
        check(both[i], "fmi2FreeFMUstate", both[i]->free_state(both[i]->c, &restored[i]));
        if (saved[i] || restored[i]) die("fmi2FreeFMUstate left the handle set");
        free(bytes[i]);
    }

    /* reset and a second run from the start: the same 1000 steps */
    for (int i = 0; i < 2; i++) check(both[i], "fmi2Reset", both[i]->reset(both[i]->c));
    start_pair(&plant, &controller, &p2c, &c2p, stop);
    if (steps(&plant, &controller, &p2c, &c2p, 0.0, h, 1000) != reference) die("the run after fmi2Reset differs");

    /* terminate; then a step is refused; free */
    for (int i = 0; i < 2; i++) {
        check(both[i], "fmi2Terminate", both[i]->terminate(both[i]->c));
        expect(both[i], "fmi2DoStep after terminate", both[i]->do_step(both[i]->c, 1.0, h, 1), fmi2Error);
    }
    fmu_free(&controller);
    fmu_free(&plant);
    printf("lifecycle: ok (tension after 1 s: %.17g N)\n", reference);
    return 0;
}

/* ---- main: one subcommand per mode ------------------------------------------------------ */
static const struct {
    const char *name;
    int (*run)(int argc, char **argv); /* the arguments after the mode */
} modes[] = {
    {"cosim", mode_cosim},
    {"lifecycle", mode_lifecycle},
};

int main(int argc, char **argv) {
    if (argc >= 2)
        for (size_t i = 0; i < sizeof modes / sizeof modes[0]; i++)
            if (strcmp(argv[1], modes[i].name) == 0) return modes[i].run(argc - 2, argv + 2);
    fprintf(stderr, "usage: fmu_host MODE ARGS...; modes:");
    for (size_t i = 0; i < sizeof modes / sizeof modes[0]; i++) fprintf(stderr, " %s", modes[i].name);
    fputc('\n', stderr);
    return 2;
}
