/* A toy game loop: a trained hsac policy (hsac export) drives an hsac env, with the env settings the
 * policy was trained with, through the C API, one agent per call as a game would, and reports the
 * return over whole episodes. With the policy's own
 * evaluation protocol (the defaults) it reproduces `hsac eval --policy FILE` exactly: the same envs
 * (env i seeded from (seed, i)), the same episodes per env, the same actions bit for bit.
 *
 * Usage: game_loop POLICY [EPISODES [SEED]]
 * Prints one line: env, episodes, return mean (%.17g) and the success rate. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <hsac/env.h>
#include <hsac/policy.h>

static void* must(void* p) {
    if (!p) {
        fprintf(stderr, "game_loop: out of memory\n");
        exit(1);
    }
    return p;
}

int main(int argc, char** argv) {
    if (argc < 2 || argc > 4) {
        fprintf(stderr, "usage: game_loop POLICY [EPISODES [SEED]]\n");
        return 2;
    }
    hsac_error err;
    hsac_policy* pol = hsac_policy_load(argv[1], &err);
    if (!pol) {
        fprintf(stderr, "game_loop: %s\n", err.message);
        return 2;
    }
    hsac_policy_info info;
    hsac_policy_info_get(pol, &info);
    const int episodes = argc > 2 ? atoi(argv[2]) : info.eval_episodes;
    const uint64_t seed = argc > 3 ? strtoull(argv[3], NULL, 10) : info.eval_seed;
    const int m = info.eval_envs < episodes ? info.eval_envs : episodes; /* envs stepped together */
    if (episodes < 1) {
        fprintf(stderr, "game_loop: episodes must be positive\n");
        return 2;
    }
    hsac_env* env = hsac_env_new(info.env, m, seed, &err);
    if (!env) {
        fprintf(stderr, "game_loop: %s\n", err.message);
        return 2;
    }
    /* the env settings the policy was trained with (drive's hand_brake, ...): a flat JSON object */
    for (const char* o = hsac_policy_env_options(pol); (o = strchr(o, '"')) != NULL;) {
        char name[64];
        double value;
        int used = 0;
        if (sscanf(o, "\"%63[^\"]\":%lf%n", name, &value, &used) != 2) break;
        if (hsac_env_set_option(env, name, value, &err) != HSAC_OK) {
            fprintf(stderr, "game_loop: %s\n", err.message);
            return 2;
        }
        o += used;
    }
    hsac_env_info ei;
    hsac_env_info_get(env, &ei);
    if (ei.obs_size != info.obs_size || ei.num_columns < info.num_columns ||
        info.num_discrete > ei.discrete_width) {
        fprintf(stderr, "game_loop: the policy does not fit env '%s'\n", info.env);
        return 2;
    }
    hsac_workspace* ws = hsac_workspace_new(pol, 1, &err);
    float* obs = must(calloc((size_t)m * (size_t)ei.obs_size, sizeof(float)));
    float* next = must(calloc((size_t)m * (size_t)ei.obs_size, sizeof(float)));
    int32_t* discrete = must(calloc((size_t)m * (size_t)ei.discrete_width, sizeof(int32_t)));
    float* normalized = must(calloc((size_t)m * (size_t)ei.num_columns, sizeof(float)));
    float* params = must(calloc((size_t)(info.num_columns + 1), sizeof(float)));
    float* reward = must(calloc((size_t)m, sizeof(float)));
    uint8_t* term = must(calloc((size_t)m, 1));
    uint8_t* trunc = must(calloc((size_t)m, 1));
    uint8_t* succ = must(calloc((size_t)m, 1));
    int* quota = must(calloc((size_t)m, sizeof(int)));
    double* ret = must(calloc((size_t)m, sizeof(double)));
    /* env i plays episodes i, i + m, ...: the evaluation's order */
    int active = 0;
    for (int i = 0; i < m; i++) {
        quota[i] = episodes / m + (i < episodes % m ? 1 : 0);
        active += quota[i] > 0;
    }
    hsac_env_reset(env, obs);
    double sum = 0;
    int done = 0, successes = 0;
    while (active > 0) {
        /* every agent decides from its own observation */
        for (int i = 0; i < m; i++) {
            const hsac_action out = {discrete + (size_t)i * (size_t)ei.discrete_width, params,
                                     normalized + (size_t)i * (size_t)ei.num_columns};
            if (info.num_discrete == 0) discrete[(size_t)i * (size_t)ei.discrete_width] = 0;
            const hsac_status st =
                hsac_policy_act(pol, ws, obs + (size_t)i * (size_t)ei.obs_size, HSAC_DETERMINISTIC, 0, &out);
            if (st != HSAC_OK) {
                fprintf(stderr, "game_loop: act failed (%d)\n", (int)st);
                return 1;
            }
        }
        const hsac_env_step_out step = {next, NULL, reward, term, trunc, succ};
        hsac_env_step(env, discrete, normalized, &step);
        for (int i = 0; i < m; i++) {
            if (quota[i] == 0) continue;
            ret[i] += (double)reward[i];
            if (term[i] || trunc[i]) {
                sum += ret[i];
                successes += succ[i] ? 1 : 0;
                done++;
                ret[i] = 0;
                if (--quota[i] == 0) active--;
            }
        }
        float* t = obs;
        obs = next;
        next = t;
    }
    printf("game_loop: %s, %d episodes, return %.17g, success %.17g\n", info.env, done, sum / done,
           (double)successes / done);
    hsac_workspace_free(ws);
    hsac_env_free(env);
    hsac_policy_free(pol);
    free(obs);
    free(next);
    free(discrete);
    free(normalized);
    free(params);
    free(reward);
    free(term);
    free(trunc);
    free(succ);
    free(quota);
    free(ret);
    return 0;
}
