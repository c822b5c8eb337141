// The single place Catch2 is included (v2 single header), so a move to v3 touches one file.
#pragma once

#include <catch2/catch.hpp>
