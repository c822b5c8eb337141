// Writes synthetic policy files of every action representation and network option the ONNX export
// handles (tests/capi/onnx_export.sh): MP-DQN's passthrough with tanh layers (Goal's shape), two
// discrete components with an independent flowed head and leaky ReLU, a conditioned head, and a
// continuous-only policy. Usage: capi_make_policy DIR  ->  DIR/NAME.hsac, one "NAME OBS" line each.
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "nn/policy.h"
#include "nn/policy_file.h"
#include "tests/support/action_space.h"

namespace hn = hsac::nn;

namespace {

using hsac::test::comp;

bool write(const std::string& dir, const std::string& name, hn::PolicyFile f, unsigned seed) {
    hn::ParamLayout layout;
    const hn::Policy pol = hn::policy_layout(layout, f.spec);
    f.params.assign(layout.size, 0.0f);
    hn::policy_init(f.params.data(), pol, seed);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-0.6f, 0.6f);
    for (std::size_t h = 0; h < pol.lay.heads.size(); h++)  // flows away from the identity
        for (int t = 0; t < pol.lay.heads[h].flows; t++) {
            float* p = f.params.data() + pol.flow_off[h] + std::size_t(t) * (pol.lay.heads[h].dims + 2);
            p[pol.lay.heads[h].dims] = u(rng);
            p[pol.lay.heads[h].dims + 1] = u(rng);
        }
    const std::string bytes = hn::policy_file_encode(f);
    const std::string path = dir + "/" + name + ".hsac";
    std::FILE* fp = std::fopen(path.c_str(), "wb");
    if (!fp || std::fwrite(bytes.data(), 1, bytes.size(), fp) != bytes.size() || std::fclose(fp) != 0) {
        std::fprintf(stderr, "make_policy: cannot write %s\n", path.c_str());
        return false;
    }
    std::printf("%s %d\n", name.c_str(), f.spec.obs);
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: capi_make_policy DIR\n");
        return 2;
    }
    const std::string dir = argv[1];
    using M = hn::ContinuousMode;
    bool ok = true;
    {  // Goal's shape with MP-DQN's passthrough, tanh torso
        hn::PolicyFile f;
        f.env = "synthetic";
        f.spec.obs = 17;
        f.spec.hidden = {32, 32};
        f.spec.act = hsac::kernels::Act::Tanh;
        f.spec.head_gain = 1.0f;
        f.spec.space.discrete = {3};
        f.spec.space.continuous = {comp(2, M::PerAction, 0, 0, -1.0f, 1.0f),
                                   comp(1, M::PerAction, 1, 0, 0.0f, 5.0f),
                                   comp(1, M::PerAction, 2, 0, -3.0f, 3.0f)};
        std::mt19937 rng(3);
        std::uniform_real_distribution<float> u(-0.3f, 0.3f);
        f.spec.passthrough.resize(std::size_t(4) * 18);
        for (float& v : f.spec.passthrough) v = u(rng);
        ok = ok && write(dir, "passthrough", f, 1);
    }
    {  // two discrete components, an independent 2-d head with flows, leaky ReLU
        hn::PolicyFile f;
        f.env = "synthetic";
        f.spec.obs = 6;
        f.spec.hidden = {16};
        f.spec.act = hsac::kernels::Act::LeakyRelu;
        f.spec.head_gain = 1.0f;
        f.spec.space.discrete = {3, 2};
        f.spec.space.continuous = {comp(2, M::Independent, -1, 2, -2.0f, 2.0f)};
        ok = ok && write(dir, "multi", f, 2);
    }
    {  // a head per action of the discrete component, with a flow
        hn::PolicyFile f;
        f.env = "synthetic";
        f.spec.obs = 5;
        f.spec.hidden = {24, 8};
        f.spec.head_gain = 1.0f;
        f.spec.space.discrete = {4};
        f.spec.space.continuous = {comp(2, M::Conditioned, -1, 1, -1.0f, 1.0f)};
        ok = ok && write(dir, "conditioned", f, 3);
    }
    {  // continuous only: no discrete output
        hn::PolicyFile f;
        f.env = "synthetic";
        f.spec.obs = 3;
        f.spec.hidden = {64, 64};
        f.spec.head_gain = 1.0f;
        f.spec.space.continuous = {comp(3, M::Independent, -1, 3, -2.0f, 2.0f)};
        ok = ok && write(dir, "continuous", f, 4);
    }
    return ok ? 0 : 1;
}
