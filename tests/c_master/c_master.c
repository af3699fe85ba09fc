/* A small FMI 2.0 Co-Simulation master for the memory check of issue 13
 * (scripts/valgrind runs it under valgrind memcheck) and a plain test
 * (tests/c_master.rs runs it without valgrind).
 *
 * Built against the FMI 2.0 headers that fmpy ships (fmpy/c-code), it
 * dlopens the extracted shared objects of both units, Laryngoscopy.so and
 * HandForceController.so, and CYCLES times for each: instantiate, setup,
 * initialise with parameters, simulate STEPS communication steps, get and
 * set the FMU state (the restored run must repeat the outputs bit for bit),
 * serialise and deserialise it (likewise), reset, initialise again, step,
 * terminate, free. Exit status 0 when every call returned what it should.
 *
 *   c_master LARYNGOSCOPY_SO RESOURCES_URI CONTROLLER_SO [CYCLES [STEPS]]
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* The GUIDs of the two archives' modelDescription.xml, given at compile
 * time (-DLARYNGOSCOPY_GUID='"{...}"' -DCONTROLLER_GUID='"{...}"'; the
 * test and scripts/valgrind read them from the FMUs), so that a change of
 * the variable interface needs no edit here. */
#ifndef LARYNGOSCOPY_GUID
#error "compile with -DLARYNGOSCOPY_GUID='\"{...}\"' (the GUID of fmu/Laryngoscopy.fmu)"
#endif
#ifndef CONTROLLER_GUID
#error "compile with -DCONTROLLER_GUID='\"{...}\"' (the GUID of fmu/HandForceController.fmu)"
#endif

typedef struct {
    void *handle;
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *freeInstance;
    fmi2SetupExperimentTYPE *setupExperiment;
    fmi2EnterInitializationModeTYPE *enterInitializationMode;
    fmi2ExitInitializationModeTYPE *exitInitializationMode;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *getReal;
    fmi2SetRealTYPE *setReal;
    fmi2SetIntegerTYPE *setInteger;
    fmi2SetBooleanTYPE *setBoolean;
    fmi2GetFMUstateTYPE *getFMUstate;
    fmi2SetFMUstateTYPE *setFMUstate;
    fmi2FreeFMUstateTYPE *freeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *serializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *serializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *deSerializeFMUstate;
    fmi2DoStepTYPE *doStep;
} Api;

static int failures = 0;
static int errors_logged = 0;

#define CHECK(cond, ...)                                                      \
    do {                                                                      \
        if (!(cond)) {                                                        \
            fprintf(stderr, "c_master: FAILED %s:%d: ", __FILE__, __LINE__); \
            fprintf(stderr, __VA_ARGS__);                                     \
            fputc('\n', stderr);                                              \
            failures++;                                                       \
        }                                                                     \
    } while (0)

#define OK(call) CHECK((call) == fmi2OK, "%s", #call)

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    if (status < fmi2Warning) return;
    char buf[2048];
    va_list ap;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    fprintf(stderr, "[%d] %s %s: %s\n", (int)status, name ? name : "?",
            category ? category : "?", buf);
    if (status >= fmi2Error) errors_logged++;
}

static void *sym(void *h, const char *name) {
    void *f = dlsym(h, name);
    if (!f) {
        fprintf(stderr, "c_master: %s: %s\n", name, dlerror());
        exit(2);
    }
    return f;
}

static Api load(const char *path) {
    Api a;
    a.handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!a.handle) {
        fprintf(stderr, "c_master: dlopen %s: %s\n", path, dlerror());
        exit(2);
    }
#define S(field, name) a.field = (name##TYPE *)sym(a.handle, #name)
    S(instantiate, fmi2Instantiate);
    S(freeInstance, fmi2FreeInstance);
    S(setupExperiment, fmi2SetupExperiment);
    S(enterInitializationMode, fmi2EnterInitializationMode);
    S(exitInitializationMode, fmi2ExitInitializationMode);
    S(terminate, fmi2Terminate);
    S(reset, fmi2Reset);
    S(getReal, fmi2GetReal);
    S(setReal, fmi2SetReal);
    S(setInteger, fmi2SetInteger);
    S(setBoolean, fmi2SetBoolean);
    S(getFMUstate, fmi2GetFMUstate);
    S(setFMUstate, fmi2SetFMUstate);
    S(freeFMUstate, fmi2FreeFMUstate);
    S(serializedFMUstateSize, fmi2SerializedFMUstateSize);
    S(serializeFMUstate, fmi2SerializeFMUstate);
    S(deSerializeFMUstate, fmi2DeSerializeFMUstate);
    S(doStep, fmi2DoStep);
#undef S
    return a;
}

/* One unit's description for the generic cycle. */
typedef struct {
    const char *name;
    const char *guid;
    const char *resources;
    const fmi2ValueReference *outputs;
    size_t n_outputs;
    fmi2ValueReference input;
    double step;
    /* parameters of cycle k, set in initialisation mode */
    void (*parameters)(const Api *, fmi2Component, int k);
    /* the input at communication point t of cycle k */
    double (*input_at)(int k, double t);
} Unit;

/* Laryngoscopy: blade_force 1; outputs view .. volume_ratio 100..106;
 * material 200, stiffness 201, use_builtin_load_curve 207. */
static const fmi2ValueReference LAR_OUT[] = {100, 101, 102, 103, 104, 105, 106};
static void lar_parameters(const Api *a, fmi2Component c, int k) {
    const fmi2ValueReference material = 200, stiffness = 201, builtin = 207;
    const fmi2Integer m = 1 + k % 4; /* linear, Mooney-Rivlin, viscoelastic, SVK */
    const fmi2Real e = 2.0e5 + 5.0e4 * (k % 3);
    const fmi2Boolean off = fmi2False;
    OK(a->setInteger(c, &material, 1, &m));
    OK(a->setReal(c, &stiffness, 1, &e));
    OK(a->setBoolean(c, &builtin, 1, &off));
}
static double lar_input(int k, double t) { return (5.0 + k % 3) * (t + 1.0); }

/* HandForceController: view 1; outputs blade_force, force_demand,
 * view_error 100..102; proportional_gain 201, force_limit 203. */
static const fmi2ValueReference HFC_OUT[] = {100, 101, 102};
static void hfc_parameters(const Api *a, fmi2Component c, int k) {
    const fmi2ValueReference vr[] = {201, 203};
    const fmi2Real v[] = {600.0 + 100.0 * (k % 4), 40.0 + k % 5};
    OK(a->setReal(c, vr, 2, v));
}
static double hfc_input(int k, double t) { return 0.004 + 0.001 * (k % 3) + 0.002 * t; }

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

static void outputs(const Api *a, fmi2Component c, const Unit *u, double *out) {
    OK(a->getReal(c, u->outputs, u->n_outputs, out));
}

/* Steps from t over n steps; the outputs after the last step in `out`. */
static double run(const Api *a, fmi2Component c, const Unit *u, int k, double t, int n,
                  double *out) {
    for (int i = 0; i < n; i++) {
        const fmi2Real x = u->input_at(k, t);
        OK(a->setReal(c, &u->input, 1, &x));
        OK(a->doStep(c, t, u->step, fmi2True));
        t += u->step;
    }
    outputs(a, c, u, out);
    return t;
}

static void initialise(const Api *a, fmi2Component c, const Unit *u, int k) {
    OK(a->setupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    OK(a->enterInitializationMode(c));
    u->parameters(a, c, k);
    OK(a->exitInitializationMode(c));
}

static void cycle(const Api *a, const Unit *u, int k, int steps) {
    char name[64];
    snprintf(name, sizeof name, "%s_%d", u->name, k);
    fmi2Component c = a->instantiate(name, fmi2CoSimulation, u->guid, u->resources, &CALLBACKS,
                                     fmi2False, fmi2False);
    CHECK(c != NULL, "fmi2Instantiate %s", name);
    if (!c) return;
    double first[16], again[16], restored[16];
    initialise(a, c, u, k);
    double t = run(a, c, u, k, 0.0, steps, first);

    /* get the state, run on, restore, run on again: the same outputs */
    fmi2FMUstate s = NULL;
    OK(a->getFMUstate(c, &s));
    run(a, c, u, k, t, steps, again);
    OK(a->setFMUstate(c, s));
    run(a, c, u, k, t, steps, restored);
    CHECK(memcmp(again, restored, u->n_outputs * sizeof(double)) == 0,
          "%s: outputs after fmi2SetFMUstate differ", name);

    /* serialise, deserialise into a new state, restore it, run on */
    size_t size = 0;
    OK(a->serializedFMUstateSize(c, s, &size));
    fmi2Byte *bytes = malloc(size);
    OK(a->serializeFMUstate(c, s, bytes, size));
    fmi2FMUstate d = NULL;
    OK(a->deSerializeFMUstate(c, bytes, size, &d));
    OK(a->setFMUstate(c, d));
    run(a, c, u, k, t, steps, restored);
    CHECK(memcmp(again, restored, u->n_outputs * sizeof(double)) == 0,
          "%s: outputs after fmi2DeSerializeFMUstate differ", name);
    /* a corrupted blob is refused (the envelope's CRC-32) and leaks nothing */
    bytes[size / 2] ^= 0x10;
    fmi2FMUstate bad = NULL;
    CHECK(a->deSerializeFMUstate(c, bytes, size, &bad) == fmi2Error,
          "%s: a flipped bit was accepted", name);
    free(bytes);
    /* deserialising into an existing state overwrites it */
    OK(a->getFMUstate(c, &d));
    OK(a->freeFMUstate(c, &s));
    OK(a->freeFMUstate(c, &d));
    CHECK(s == NULL && d == NULL, "fmi2FreeFMUstate leaves NULL");

    /* reset, initialise again: the first run again, bit for bit */
    OK(a->reset(c));
    initialise(a, c, u, k);
    run(a, c, u, k, 0.0, steps, again);
    CHECK(memcmp(first, again, u->n_outputs * sizeof(double)) == 0,
          "%s: outputs after fmi2Reset differ", name);
    /* a state left unfreed is freed with the instance */
    OK(a->getFMUstate(c, &s));
    OK(a->terminate(c));
    a->freeInstance(c);
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr,
                "usage: %s LARYNGOSCOPY_SO RESOURCES_URI CONTROLLER_SO [CYCLES [STEPS]]\n",
                argv[0]);
        return 2;
    }
    const int cycles = argc > 4 ? atoi(argv[4]) : 4;
    const int steps = argc > 5 ? atoi(argv[5]) : 2;
    Api lar = load(argv[1]), hfc = load(argv[3]);
    const Unit units[2] = {
        {"laryngoscopy", LARYNGOSCOPY_GUID, argv[2], LAR_OUT, 7, 1, 1.0, lar_parameters,
         lar_input},
        {"controller", CONTROLLER_GUID, NULL, HFC_OUT, 3, 1, 0.05, hfc_parameters, hfc_input},
    };
    const Api *apis[2] = {&lar, &hfc};
    for (int k = 0; k < cycles; k++)
        for (int u = 0; u < 2; u++) cycle(apis[u], &units[u], k, steps);
    dlclose(lar.handle);
    dlclose(hfc.handle);
    printf("c_master: %d cycles x 2 units, %d steps each, %d failures, %d errors logged\n",
           cycles, steps, failures, errors_logged);
    /* the one error each cycle logs is the refused corrupted blob */
    return failures == 0 && errors_logged == 2 * cycles ? 0 : 1;
}
