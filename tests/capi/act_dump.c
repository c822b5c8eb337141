/* The C API's deterministic actions on given observations, written as raw arrays (for the ONNX
 * comparison, tests/capi/onnx_export.sh). Also proves the headers compile as C99.
 * Usage: act_dump POLICY OBS.f32 N OUT_DIR  ->  OUT_DIR/discrete.i32, continuous.f32, normalized.f32 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hsac/env.h"
#include "hsac/policy.h"

static int write_file(const char* dir, const char* name, const void* data, size_t bytes) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE* f = fopen(path, "wb");
    if (!f || fwrite(data, 1, bytes, f) != bytes) {
        fprintf(stderr, "act_dump: cannot write %s\n", path);
        return 1;
    }
    return fclose(f) != 0;
}

int main(int argc, char** argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: act_dump POLICY OBS.f32 N OUT_DIR\n");
        return 2;
    }
    hsac_error err;
    hsac_policy* pol = hsac_policy_load(argv[1], &err);
    if (!pol) {
        fprintf(stderr, "act_dump: %s (code %d)\n", err.message, err.code);
        return 2;
    }
    hsac_policy_info info;
    hsac_policy_info_get(pol, &info);
    const int n = atoi(argv[3]);
    float* obs = malloc(sizeof(float) * (size_t)n * (size_t)info.obs_size);
    int32_t* d = malloc(sizeof(int32_t) * (size_t)n * (size_t)(info.num_discrete + 1));
    float* c = malloc(sizeof(float) * (size_t)n * (size_t)(info.num_columns + 1));
    float* b = malloc(sizeof(float) * (size_t)n * (size_t)(info.num_columns + 1));
    FILE* f = fopen(argv[2], "rb");
    if (!f || fread(obs, sizeof(float) * (size_t)info.obs_size, (size_t)n, f) != (size_t)n) {
        fprintf(stderr, "act_dump: cannot read %d observations from %s\n", n, argv[2]);
        return 2;
    }
    fclose(f);
    hsac_workspace* ws = hsac_workspace_new(pol, 1, &err);
    for (int r = 0; r < n; r++) { /* one agent at a time, as a game would */
        const hsac_action out = {d + (size_t)r * (size_t)info.num_discrete, c + (size_t)r * (size_t)info.num_columns,
                                 b + (size_t)r * (size_t)info.num_columns};
        const hsac_status st = hsac_policy_act(pol, ws, obs + (size_t)r * (size_t)info.obs_size,
                                               HSAC_DETERMINISTIC, 0, &out);
        if (st != HSAC_OK) {
            fprintf(stderr, "act_dump: act failed with %d on row %d\n", (int)st, r);
            return 1;
        }
    }
    int rc = 0;
    if (info.num_discrete > 0)
        rc |= write_file(argv[4], "discrete.i32", d, sizeof(int32_t) * (size_t)n * (size_t)info.num_discrete);
    if (info.num_columns > 0) {
        rc |= write_file(argv[4], "continuous.f32", c, sizeof(float) * (size_t)n * (size_t)info.num_columns);
        rc |= write_file(argv[4], "normalized.f32", b, sizeof(float) * (size_t)n * (size_t)info.num_columns);
    }
    printf("act_dump: %d actions of a policy for %s (obs %d, %d discrete, %d columns)\n", n, info.env,
           info.obs_size, info.num_discrete, info.num_columns);
    hsac_workspace_free(ws);
    hsac_policy_free(pol);
    free(obs);
    free(d);
    free(c);
    free(b);
    return rc;
}
