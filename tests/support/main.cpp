// the one Catch2 main for every test binary
#define CATCH_CONFIG_MAIN
#include "tests/support/catch.h"
