#include <cmath>
#include <stdexcept>

#include "run/csv.h"
#include "tests/support/catch.h"

namespace hr = hsac::run;

TEST_CASE("csv tables are read by column name", "[run]") {
    const hr::CsvTable t = hr::csv_parse("a,b,c\n1,2.5,\n\n-3,1e3,x\r\n", "t.csv");
    REQUIRE(t.header == std::vector<std::string>{"a", "b", "c"});
    REQUIRE(t.rows.size() == 2);
    CHECK(t.column("b") == 1);
    CHECK(t.column("z") == -1);
    CHECK(t.numbers("a") == std::vector<double>{1, -3});
    CHECK(t.numbers("b") == std::vector<double>{2.5, 1000});
    CHECK_THROWS_WITH(t.numbers("c"), Catch::Contains("t.csv row 2 column 'c'") && Catch::Contains("'x'"));
    CHECK_THROWS_WITH(t.numbers("z"), Catch::Contains("no column 'z'"));
    CHECK(std::isnan(hr::csv_cell_number("", "w")));
}

TEST_CASE("malformed csv text is refused by line", "[run]") {
    CHECK_THROWS_WITH(hr::csv_parse("a,b\n1,2,3\n", "m.csv"),
                      Catch::Contains("m.csv: line 2 has 3 cells, the header 2"));
    CHECK_THROWS_WITH(hr::csv_parse("a,a\n", "m.csv"), Catch::Contains("names column 'a' twice"));
    CHECK_THROWS_WITH(hr::csv_parse("a,,b\n", "m.csv"), Catch::Contains("header column 2 has no name"));
    CHECK_THROWS_WITH(hr::csv_parse("\n\n", "m.csv"), Catch::Contains("no header"));
    CHECK_THROWS_WITH(hr::csv_cell_number("1.5x", "here"), Catch::Contains("here: '1.5x' is not a number"));
    CHECK_THROWS_WITH(hr::csv_cell_number("1e999", "here"), Catch::Contains("not a number"));
}
