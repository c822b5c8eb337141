// The policy file: a round trip keeps every field and parameter, and a damaged file is refused by
// name, also when its checksum was recomputed after the damage (a seeded mutation loop).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <stdexcept>
#include <string>

#include "nn/blob.h"
#include "nn/policy_file.h"
#include "tests/support/catch.h"

namespace hn = hsac::nn;

namespace {

// a parameterised policy with flows on one head, its parameters initialised
hn::PolicyFile sample_policy() {
    hn::PolicyFile f;
    f.env = "goal";
    f.eval = {8, 500, 1234567};
    f.spec.obs = 5;
    f.spec.hidden = {7, 3};
    f.spec.act = hsac::kernels::Act::Tanh;
    f.spec.space = hn::action_space_parameterised({2, 0, 1}, -1.0f, 1.0f, 0);
    f.spec.space.continuous[0].flows = 2;
    // MP-DQN's passthrough: C × (obs + 1) values
    for (int k = 0; k < 3 * 6; k++) f.spec.passthrough.push_back(0.01f * float(k - 9));
    hn::ParamLayout layout;
    const hn::Policy pol = hn::policy_layout(layout, f.spec);
    f.params.assign(layout.size, 0.0f);
    hn::policy_init(f.params.data(), pol, 11);
    return f;
}

// bytes with the checksum recomputed, as a deliberate forgery would have it
std::string rechecksum(std::string b) {
    const std::uint64_t h = hn::fnv1a64(std::string_view(b).substr(0, b.size() - 8));
    std::memcpy(b.data() + b.size() - 8, &h, 8);
    return b;
}

}  // namespace

TEST_CASE("a policy file round-trips every field", "[nn]") {
    hn::PolicyFile f = sample_policy();
    f.env_options = R"({"hand_brake":0.0})";
    const hn::PolicyFile g = hn::policy_file_decode(hn::policy_file_encode(f), "p.hsacpolicy");
    CHECK(g.env == f.env);
    CHECK(g.eval.envs == 8);
    CHECK(g.eval.episodes == 500);
    CHECK(g.eval.seed == 1234567);
    CHECK(g.spec.obs == f.spec.obs);
    CHECK(g.spec.hidden == f.spec.hidden);
    CHECK(g.spec.act == f.spec.act);
    CHECK(g.spec.log_std_min == f.spec.log_std_min);
    CHECK(g.spec.space.discrete == f.spec.space.discrete);
    REQUIRE(g.spec.space.continuous.size() == f.spec.space.continuous.size());
    CHECK(g.spec.space.continuous[0].flows == 2);
    CHECK(g.spec.space.continuous[1].action == 2);
    CHECK(g.spec.passthrough == f.spec.passthrough);
    CHECK(g.params == f.params);
    CHECK(g.env_options == f.env_options);
    CHECK(hn::policy_file_encode(g) == hn::policy_file_encode(f));
}

TEST_CASE("a well-formed but wrong policy file is refused by field", "[nn]") {
    auto refused = [](hn::PolicyFile f, const char* field) {
        CHECK_THROWS_WITH(hn::policy_file_decode(hn::policy_file_encode(f), "p"), Catch::Contains(field));
    };
    hn::PolicyFile f = sample_policy();
    f.params.pop_back();
    refused(f, "'parameters' has");
    f = sample_policy();
    f.params[3] = std::nanf("");
    refused(f, "parameter 3 is not finite");
    f = sample_policy();
    f.spec.hidden = {0};
    refused(f, "'hidden'");
    f = sample_policy();
    f.spec.hidden.assign(17, 4);
    refused(f, "at most 16");
    f = sample_policy();
    f.spec.obs = 0;
    refused(f, "'obs'");
    f = sample_policy();
    f.spec.space.continuous[0].action = 9;
    refused(f, "invalid");
    f = sample_policy();
    f.spec.log_std_min = 3;
    refused(f, "log_std");
    f = sample_policy();
    f.env.clear();
    refused(f, "'env'");
    f = sample_policy();
    f.eval.envs = 0;
    refused(f, "'eval.envs'");
    const std::string b = hn::policy_file_encode(sample_policy());
    CHECK_THROWS_WITH(hn::policy_file_decode(b.substr(0, b.size() - 9), "p"), Catch::Contains("checksum"));
    CHECK_THROWS_WITH(hn::policy_file_decode("hsac-checkpoint......", "p"), Catch::Contains("p:"));
}

namespace {

struct MutationCounts {
    long refused = 0, accepted = 0;
};

// n seeded mutations (overwritten bytes, cuts, inserts; checksum recomputed) of a valid policy file
MutationCounts mutate_policy_files(long n, std::uint64_t seed) {
    const std::string good = hn::policy_file_encode(sample_policy());
    std::mt19937_64 g(seed);
    MutationCounts c;
    for (long t = 0; t < n; t++) {
        std::string b = good;
        const int edits = 1 + int(g() % 4);
        for (int e = 0; e < edits; e++) {
            const std::size_t at = g() % (b.size() - 8);
            switch (g() % 3) {
                case 0:
                    b[at] = char(g());
                    break;  // overwrite a byte
                case 1:
                    b.erase(at, 1 + g() % 8);
                    break;  // cut
                default:
                    b.insert(at, std::string(1 + g() % 8, char(g())));
                    break;  // grow
            }
        }
        try {
            const hn::PolicyFile f = hn::policy_file_decode(rechecksum(b), "p");
            c.accepted++;
            for (float p : f.params) REQUIRE(std::isfinite(p));
        } catch (const std::runtime_error&) {
            c.refused++;
        }
    }
    return c;
}

}  // namespace

TEST_CASE("mutated policy files with recomputed checksums never crash", "[nn]") {
    const MutationCounts c = mutate_policy_files(3000, 2024);
    CHECK(c.refused > 2500);  // almost every mutation breaks a field; the few accepted ones are valid files
    CHECK(c.refused + c.accepted == 3000);
}

// the long run: HSAC_FUZZ_CASES=100000 build-dev/bin/test_nn "[.fuzz]"
TEST_CASE("policy file fuzz, long: HSAC_FUZZ_CASES mutations (default 1e5)", "[.fuzz]") {
    const char* env = std::getenv("HSAC_FUZZ_CASES");
    const long n = env ? std::atol(env) : 100000;
    const MutationCounts c = mutate_policy_files(n, 20261216);
    std::printf("policy file fuzz: %ld mutations, %ld refused, %ld accepted, 0 crashes\n", n, c.refused,
                c.accepted);
    CHECK(c.refused + c.accepted == n);
}
