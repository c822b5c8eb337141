/* hsac/env.h: hsac's registered environments (Platform, Goal, Pendulum, ...) from C (C99), for a game
 * loop or a test harness that drives a policy of hsac/policy.h on the same envs `hsac eval` uses.
 *
 *     hsac_env* env = hsac_env_new("platform", 16, seed, &err);  // 16 envs, env i seeded from (seed, i)
 *     hsac_env_reset(env, obs);                                  // obs (16, obs_size)
 *     hsac_env_step(env, discrete, normalized, &step);           // auto-resets ended episodes
 *
 * Actions are what hsac_policy_act writes: per env a row of discrete choices (one per component; a
 * single 0 for a continuous-only env) and a row of the policy's normalized continuous columns in
 * [-1, 1] (the env maps them to its units). Env i draws from its own stream, so its episodes do not
 * depend on the other envs. Allocates nothing while stepping. Not thread safe per env object.
 */
#ifndef HSAC_ENV_H
#define HSAC_ENV_H

#include <stddef.h>
#include <stdint.h>

#include "hsac/policy.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hsac_env hsac_env;

typedef struct hsac_env_info {
    const char* name;
    int num_envs;
    int obs_size;          /* floats per observation */
    int discrete_width;    /* int32 per discrete row: max(1, discrete components) */
    int num_columns;       /* floats per normalized continuous row (at least 1) */
    int max_episode_steps; /* the time limit that sets `truncated` */
} hsac_env_info;

/* what one step gives, caller-owned arrays of num_envs rows; success and final_obs may be NULL */
typedef struct hsac_env_step_out {
    float* obs;          /* (n, obs_size): the observation to act on next (a new episode's first) */
    float* final_obs;    /* (n, obs_size): the last observation of an episode that ended, or NULL */
    float* reward;       /* (n) */
    uint8_t* terminated; /* (n) */
    uint8_t* truncated;  /* (n) */
    uint8_t* success;    /* (n): the episode ended in the task's success state (Goal: scored) */
} hsac_env_step_out;

/* a space-separated list of the registered env names */
HSAC_API const char* hsac_env_names(void);

/* n envs of a registered env; NULL with *err filled for an unknown name or n outside [1, 4096] */
HSAC_API hsac_env* hsac_env_new(const char* name, int n, uint64_t seed, hsac_error* err);
HSAC_API void hsac_env_free(hsac_env* env); /* NULL is ignored */
HSAC_API hsac_status hsac_env_info_get(const hsac_env* env, hsac_env_info* info);

/* sets one of the env's options (hsac train's --set env.NAME=VALUE; drive: hand_brake, stall_penalty,
 * crash_penalty, lookahead_past_end, kinematic_low_speed, train_margin, train_mu_min) on every env,
 * effective from the next reset or step (train_mu_min from the next reset: an episode keeps its road):
 * an env must have the options its policy was trained with, which hsac_policy_env_options (hsac/policy.h)
 * gives and `hsac eval` applies itself. HSAC_ERR_ARGUMENT with *err
 * filled for an unknown name or a value outside the option's range */
HSAC_API hsac_status hsac_env_set_option(hsac_env* env, const char* name, double value, hsac_error* err);

/* starts every env's episode; obs (n, obs_size) */
HSAC_API hsac_status hsac_env_reset(hsac_env* env, float* obs);

/* steps every env with discrete (n, discrete_width) and normalized (n, num_columns) */
HSAC_API hsac_status hsac_env_step(hsac_env* env, const int32_t* discrete, const float* normalized,
                                   const hsac_env_step_out* out);

#ifdef __cplusplus
}
#endif

#endif /* HSAC_ENV_H */
