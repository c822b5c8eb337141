#include "envs/batch.h"

namespace hsac::envs {

#define HSAC_ENV_BATCH_INSTANTIATE(T, R)                                \
    template EnvBatch<T, R> env_batch_create<T, R>(int, std::uint64_t); \
    template void reset_range<T, R>(EnvBatch<T, R>&, int, int, float*); \
    template void step_range<T, R>(EnvBatch<T, R>&, int, int, const BatchActions&, const BatchOutputs&);
HSAC_ENV_BATCH_INSTANTIATE(PlatformTask, StreamRng)
HSAC_ENV_BATCH_INSTANTIATE(PlatformTask, NumpyRng)
HSAC_ENV_BATCH_INSTANTIATE(GoalTask, StreamRng)
HSAC_ENV_BATCH_INSTANTIATE(GoalTask, NumpyRng)
HSAC_ENV_BATCH_INSTANTIATE(PendulumTask, StreamRng)
#undef HSAC_ENV_BATCH_INSTANTIATE

}  // namespace hsac::envs
