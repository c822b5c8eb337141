#include "run/csv.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include "run/files.h"

namespace hsac::run {

namespace {

std::vector<std::string> split_cells(std::string_view line) {
    std::vector<std::string> cells;
    std::size_t start = 0;
    while (true) {
        const std::size_t comma = line.find(',', start);
        cells.emplace_back(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start));
        if (comma == std::string_view::npos) return cells;
        start = comma + 1;
    }
}

}  // namespace

int CsvTable::column(std::string_view name) const {
    for (std::size_t c = 0; c < header.size(); c++)
        if (header[c] == name) return static_cast<int>(c);
    return -1;
}

std::vector<double> CsvTable::numbers(std::string_view name) const {
    const int c = column(name);
    if (c < 0) throw std::runtime_error(what + ": no column '" + std::string(name) + "'");
    std::vector<double> v;
    v.reserve(rows.size());
    for (std::size_t r = 0; r < rows.size(); r++)
        v.push_back(csv_cell_number(rows[r][std::size_t(c)], what + " row " + std::to_string(r + 1) +
                                                                 " column '" + std::string(name) + "'"));
    return v;
}

double csv_cell_number(const std::string& cell, const std::string& where) {
    if (cell.empty()) return std::nan("");
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(cell.c_str(), &end);
    if (end == cell.c_str() || *end != '\0' || errno == ERANGE)
        throw std::runtime_error(where + ": '" + cell.substr(0, 40) + "' is not a number");
    return v;
}

CsvTable csv_parse(std::string_view text, const std::string& what) {
    CsvTable t;
    t.what = what;
    std::size_t pos = 0, line_no = 0;
    while (pos < text.size()) {
        std::size_t eol = text.find('\n', pos);
        if (eol == std::string_view::npos) eol = text.size();
        std::string_view line = text.substr(pos, eol - pos);
        pos = eol + 1;
        line_no++;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (line.find_first_not_of(" \t") == std::string_view::npos) continue;
        std::vector<std::string> cells = split_cells(line);
        if (t.header.empty()) {
            for (std::size_t c = 0; c < cells.size(); c++) {
                if (cells[c].empty())
                    throw std::runtime_error(what + ": header column " + std::to_string(c + 1) +
                                             " has no name");
                for (std::size_t d = 0; d < c; d++)
                    if (cells[d] == cells[c])
                        throw std::runtime_error(what + ": header names column '" + cells[c] + "' twice");
            }
            t.header = std::move(cells);
            continue;
        }
        if (cells.size() != t.header.size())
            throw std::runtime_error(what + ": line " + std::to_string(line_no) + " has " +
                                     std::to_string(cells.size()) + " cells, the header " +
                                     std::to_string(t.header.size()));
        t.rows.push_back(std::move(cells));
    }
    if (t.header.empty()) throw std::runtime_error(what + ": no header line");
    return t;
}

CsvTable csv_read(const std::string& path) {
    return csv_parse(read_file(path), path);
}

}  // namespace hsac::run
