#include <limits>
#include <stdexcept>
#include <vector>

#include "nn/action_space.h"
#include "tests/support/catch.h"

namespace hn = hsac::nn;
using Mode = hn::ContinuousMode;

namespace {

hn::ContinuousComponent comp(int dims, Mode mode = Mode::Independent, int action = -1, int flows = 0) {
    hn::ContinuousComponent c;
    c.dims = dims;
    c.mode = mode;
    c.action = action;
    c.flows = flows;
    return c;
}

}  // namespace

TEST_CASE("action-space validation names the problem", "[nn][action]") {
    using Catch::Contains;
    REQUIRE_THROWS_WITH(hn::action_space_validate({}), Contains("no discrete and no continuous"));
    REQUIRE_THROWS_WITH(hn::action_space_validate({{3, 0}, {}}),
                        Contains("discrete component 1 has 0 actions"));
    REQUIRE_THROWS_WITH(hn::action_space_validate({{}, {comp(0)}}),
                        Contains("continuous component 0 has 0 dimensions"));
    hn::ContinuousComponent bad = comp(2);
    bad.lo = {-1, -1};
    bad.hi = {1};
    REQUIRE_THROWS_WITH(hn::action_space_validate({{}, {bad}}), Contains("bounds need 2 lo and hi"));
    bad.hi = {1, -2};
    REQUIRE_THROWS_WITH(hn::action_space_validate({{}, {bad}}), Contains("dimension 1 has lo"));
    bad.hi = {1, std::numeric_limits<float>::infinity()};
    REQUIRE_THROWS_WITH(hn::action_space_validate({{}, {bad}}), Contains("not finite"));
    REQUIRE_THROWS_WITH(hn::action_space_validate({{}, {comp(1, Mode::Independent, -1, -1)}}),
                        Contains("radial flows"));
    REQUIRE_THROWS_WITH(hn::action_space_validate({{}, {comp(1, Mode::Conditioned)}}),
                        Contains("does not exist"));
    REQUIRE_THROWS_WITH(hn::action_space_validate({{3}, {comp(1, Mode::PerAction, 3)}}),
                        Contains("owned by action 3"));
    REQUIRE_THROWS_WITH(
        hn::action_space_validate({{3}, {comp(1, Mode::PerAction, 1), comp(2, Mode::PerAction, 1)}}),
        Contains("owns two parameter vectors"));
    hn::ContinuousComponent other = comp(1, Mode::Conditioned);
    other.discrete = 1;
    REQUIRE_THROWS_WITH(hn::action_space_validate({{3, 2}, {comp(1, Mode::PerAction, 0), other}}),
                        Contains("same one"));
    REQUIRE_THROWS_AS(hn::action_layout({{-1}, {}}), std::invalid_argument);
    REQUIRE_NOTHROW(hn::action_space_validate(hn::action_space_parameterised({1, 1, 1})));
}

TEST_CASE("layouts of the six representations", "[nn][action]") {
    SECTION("case 5, Goal: parameter vectors (2, 1, 1) owned by actions 0, 1, 2") {
        const auto L = hn::action_layout(hn::action_space_parameterised({2, 1, 1}, -1.0f, 1.0f));
        REQUIRE(L.n_logits == 3);
        REQUIRE(L.heads.size() == 3);
        REQUIRE(L.C == 4);
        REQUIRE(L.critic_cont == 4);
        REQUIRE(L.Kc == 3);
        REQUIRE(L.heads[0].action == 0);
        REQUIRE(L.heads[1].col == 2);
        REQUIRE(L.heads[2].slot == 3);
        REQUIRE(L.depends_on_discrete);
    }
    SECTION("case 5 with an action that takes no parameters") {
        const auto L = hn::action_layout(hn::action_space_parameterised({1, 0, 2}));
        REQUIRE(L.heads.size() == 2);
        REQUIRE(L.heads[1].action == 2);
        REQUIRE(L.C == 3);
    }
    SECTION("case 4: one 2-D component conditioned on 3 actions has 3 heads sharing one critic slot") {
        const auto L = hn::action_layout({{3}, {comp(2, Mode::Conditioned)}});
        REQUIRE(L.heads.size() == 3);
        REQUIRE(L.C == 6);
        REQUIRE(L.critic_cont == 2);
        for (int k = 0; k < 3; k++) {
            REQUIRE(L.heads[std::size_t(k)].slot == 0);
            REQUIRE(L.heads[std::size_t(k)].copy == k);
            REQUIRE(L.heads[std::size_t(k)].col == 2 * k);
        }
        REQUIRE(L.has_conditioned);
    }
    SECTION("cases 1, 2, 3, 6 and a mix") {
        REQUIRE(hn::action_layout({{5}, {}}).C == 0);
        const auto L2 = hn::action_layout({{}, {comp(1), comp(1), comp(1)}});
        REQUIRE(L2.D == 0);
        REQUIRE(L2.Kc == 1);
        REQUIRE(L2.heads.size() == 3);
        const auto L3 = hn::action_layout({{}, {comp(3, Mode::Independent, -1, 3)}});
        REQUIRE(L3.heads[0].flows == 3);
        const auto L6 = hn::action_layout({{2, 3, 4}, {}});
        REQUIRE(L6.logit_off == std::vector<int>{0, 2, 5});
        REQUIRE(L6.n_logits == 9);
        const auto Lm = hn::action_layout({{3, 2}, {comp(2)}});
        REQUIRE_FALSE(Lm.depends_on_discrete);
        REQUIRE(Lm.lo == std::vector<float>{-1.0f, -1.0f});
    }
    REQUIRE(hn::action_space_describe(hn::action_space_parameterised({1, 1}, -1, 1, 3)) ==
            "discrete {2}; continuous {1 per-action(0) +3 flows, 1 per-action(1) +3 flows}");
}
