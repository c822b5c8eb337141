// shared/reference/box2d's files, for the Box2D ports' tests (a copy in tests/data/reference/box2d)
#pragma once

#include <map>
#include <string>
#include <vector>

#include "envs/rng.h"
#include "tests/support/csv.h"

namespace hsac::test {

inline const std::string kBox2dRefDir = std::string(HSAC_REFERENCE_DIR) + "/box2d/";

inline std::vector<std::vector<std::string>> box2d_csv(const std::string& name) {
    return csv_rows(kBox2dRefDir + name);
}

// *_rngdraws.csv: every draw of the original's episodes, per seed in order, with its kind
inline std::map<int, std::vector<envs::Draw>> box2d_draws(const std::string& name) {
    std::map<int, std::vector<envs::Draw>> out;
    for (const auto& r : box2d_csv(name)) {
        const char kind = r[3] == "uniform" ? 'U' : r[3] == "integers" ? 'I' : r[3] == "random" ? 'R' : '?';
        REQUIRE(kind != '?');
        out[std::stoi(r[0])].push_back({kind, std::stod(r[6])});
    }
    return out;
}

}  // namespace hsac::test
