/* hsac/policy.h: a trained hsac policy inside a game loop (C99; usable from C and C++).
 *
 * A policy file (`hsac export`) holds the observation size, the action description with its bounds,
 * the network shape and the actor's parameters. Load it once; act with it from any number of threads,
 * each with its own workspace:
 *
 *     hsac_error err;
 *     hsac_policy* pol = hsac_policy_load("platform.hsac", &err);
 *     if (!pol) { fprintf(stderr, "%s\n", err.message); return 1; }
 *     hsac_workspace* ws = hsac_workspace_new(pol, 1, &err);     // one per thread
 *     int32_t choice[HSAC_MAX_DISCRETE]; float params[64];   // info.num_columns of them
 *     hsac_action act = {choice, params, NULL};
 *     hsac_policy_act(pol, ws, obs, HSAC_DETERMINISTIC, 0, &act);  // every frame; allocates nothing
 *     hsac_workspace_free(ws); hsac_policy_free(pol);
 *
 * Actions. A policy has D discrete components (one choice each, 0-based) and C continuous columns
 * (every parameter of every head, in the column order of hsac_policy_info; for parameterised actions
 * such as Platform's, column j belongs to the discrete action column_action[j] and the game reads
 * only the chosen action's columns). `continuous` receives environment units (within low/high),
 * `normalized` (optional) the same action in [-1, 1], which is what hsac's own envs take.
 *
 * Determinism. HSAC_DETERMINISTIC takes the most probable choice of each component and the mean
 * continuous action (through the flows); its result is a function of the observation alone, and is
 * the same bits as `hsac eval --policy` on the same state, alone or as a row of a batch.
 * HSAC_STOCHASTIC samples; its noise is a function of `seed` alone (the same seed and observation
 * give the same action; pass a frame counter or a per-agent stream).
 *
 * Errors. Functions that can fail return an hsac_status (HSAC_OK = 0, negative on failure) or NULL,
 * and fill *err when err is not NULL. Nothing aborts on bad input: a damaged, truncated or foreign
 * file, or one whose fields are out of range even with a valid checksum, is refused by name, and so
 * is a file whose network already gives non-finite outputs on the zero observation.
 * Nothing crosses this interface but C types.
 */
#ifndef HSAC_POLICY_H
#define HSAC_POLICY_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32) && defined(HSAC_BUILDING)
#define HSAC_API __declspec(dllexport)
#elif defined(_WIN32)
#define HSAC_API __declspec(dllimport)
#else
#define HSAC_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

#define HSAC_POLICY_API_VERSION 1
#define HSAC_MAX_DISCRETE 16 /* discrete components a policy file may hold */

typedef enum hsac_status {
    HSAC_OK = 0,
    HSAC_ERR_IO = -1,       /* the file cannot be opened or read */
    HSAC_ERR_FORMAT = -2,   /* not a valid policy file (the message names the field) */
    HSAC_ERR_ARGUMENT = -3, /* a null pointer, a batch larger than the workspace, a foreign workspace */
    HSAC_ERR_MEMORY = -4,   /* out of memory */
    HSAC_ERR_CPU = -5,      /* this CPU lacks an instruction set the library was built for */
    HSAC_ERR_NUMERIC = -6   /* a non-finite observation, or a non-finite network output (weights
                               that overflow on this observation); the action is not usable */
} hsac_status;

typedef enum hsac_mode { HSAC_DETERMINISTIC = 0, HSAC_STOCHASTIC = 1 } hsac_mode;

typedef struct hsac_error {
    int code; /* an hsac_status */
    char message[256];
} hsac_error;

typedef struct hsac_policy hsac_policy;
typedef struct hsac_workspace hsac_workspace;

/* what a policy takes and gives; the pointers stay valid while the policy is loaded */
typedef struct hsac_policy_info {
    const char* env;              /* the registry name of the env it was trained on */
    int obs_size;                 /* floats per observation */
    int num_discrete;             /* D: discrete components */
    const int32_t* choices;       /* D: the choices of each component */
    int num_columns;              /* C: continuous columns */
    const float* low;             /* C: environment-unit bounds per column */
    const float* high;            /* C */
    const int32_t* column_action; /* C: the discrete action owning the column (-1: every action) */
    int num_hidden;               /* hidden layers */
    const int32_t* hidden;        /* their widths */
    const char* activation;       /* "relu", "leaky_relu", "tanh" or "identity" */
    size_t parameters;            /* actor parameters */
    int eval_envs;                /* the run's final evaluation (hsac eval --policy's default): envs, */
    int eval_episodes;            /* episodes */
    uint64_t eval_seed;           /* and seed */
} hsac_policy_info;

/* one action (or n, row-major, for hsac_policy_act_batch); normalized may be NULL, and so may
 * discrete when D = 0 and continuous when C = 0 */
typedef struct hsac_action {
    int32_t* discrete; /* D choices per row */
    float* continuous; /* C per row, environment units, within [low, high] */
    float* normalized; /* C per row in [-1, 1], or NULL */
} hsac_action;

/* the library's version string ("0.1.0") */
HSAC_API const char* hsac_version(void);

/* a policy file from disk, or from bytes in memory (a game's asset); NULL on failure */
HSAC_API hsac_policy* hsac_policy_load(const char* path, hsac_error* err);
HSAC_API hsac_policy* hsac_policy_load_memory(const void* bytes, size_t size, hsac_error* err);
HSAC_API void hsac_policy_free(hsac_policy* policy); /* NULL is ignored */

HSAC_API hsac_status hsac_policy_info_get(const hsac_policy* policy, hsac_policy_info* info);

/* the env options the policy was trained with (hsac train's env.NAME), as the policy file keeps them:
 * a flat JSON object of numbers, {"hand_brake":1.0,...}, "{}" when the file has none (the env's
 * defaults); hsac_env_set_option (hsac/env.h) applies each; NULL for a NULL policy. Valid while the
 * policy is loaded */
HSAC_API const char* hsac_policy_env_options(const hsac_policy* policy);

/* scratch for acting on up to max_batch rows at once; one per thread (a workspace is not shared) */
HSAC_API hsac_workspace* hsac_workspace_new(const hsac_policy* policy, int max_batch, hsac_error* err);
HSAC_API void hsac_workspace_free(hsac_workspace* ws); /* NULL is ignored */

/* one observation (obs_size floats) to one action; allocates nothing */
HSAC_API hsac_status hsac_policy_act(const hsac_policy* policy, hsac_workspace* ws, const float* obs,
                                     hsac_mode mode, uint64_t seed, const hsac_action* out);

/* n agents at once: obs (n, obs_size) row-major, out rows likewise; n <= the workspace's max_batch.
 * Deterministic rows are the bits hsac_policy_act gives each alone; stochastic rows draw their noise
 * from one stream of `seed` in row order (row 0 alone is hsac_policy_act with the same seed). */
HSAC_API hsac_status hsac_policy_act_batch(const hsac_policy* policy, hsac_workspace* ws, int n,
                                           const float* obs, hsac_mode mode, uint64_t seed,
                                           const hsac_action* out);

#ifdef __cplusplus
}
#endif

#endif /* HSAC_POLICY_H */
