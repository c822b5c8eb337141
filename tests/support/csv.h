// Small CSV reading for the tests' reference files: comma-separated, double-quoted fields may hold
// commas, the first line is a header.
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "tests/support/catch.h"

namespace hsac::test {

inline std::vector<std::string> csv_split(const std::string& line, char sep) {
    std::vector<std::string> out;
    std::string cur;
    bool quoted = false;
    for (char c : line) {
        if (c == '"')
            quoted = !quoted;
        else if (c == sep && !quoted) {
            out.push_back(cur);
            cur.clear();
        } else
            cur += c;
    }
    out.push_back(cur);
    return out;
}

// every row after the header (REQUIREs the file to open)
inline std::vector<std::vector<std::string>> csv_rows(const std::string& path) {
    std::ifstream in(path);
    REQUIRE(in.good());
    std::vector<std::vector<std::string>> rows;
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line))
        if (!line.empty()) rows.push_back(csv_split(line, ','));
    return rows;
}

}  // namespace hsac::test
