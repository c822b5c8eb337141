// The one CSV reader of the run library: metrics.csv of a run (resume, sweep curves, `hsac plot`)
// and any other comma-separated table hsac writes. hsac never quotes a cell, so neither does this
// reader: a cell is the text between commas. Columns are found by name, never by position.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace hsac::run {

struct CsvTable {
    std::vector<std::string> header;
    std::vector<std::vector<std::string>> rows;  // each as wide as the header

    // the index of a named column, or -1
    int column(std::string_view name) const;

    // the cells of a named column as numbers (an empty cell is NaN); throws std::runtime_error
    // naming the column when it is missing or a cell is not a number
    std::vector<double> numbers(std::string_view name) const;

    std::string what;  // the source named in errors (a path)
};

// Parses text with a header line. Blank lines are skipped; a row of another width than the header,
// an empty or duplicate column name, or no header at all is refused (std::runtime_error naming
// `what` and the line).
CsvTable csv_parse(std::string_view text, const std::string& what);

// csv_parse of a file's contents (std::runtime_error naming the path when it cannot be read)
CsvTable csv_read(const std::string& path);

// a cell as a number: empty is NaN; anything but a whole number is refused (std::runtime_error)
double csv_cell_number(const std::string& cell, const std::string& where);

}  // namespace hsac::run
