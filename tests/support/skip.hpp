#pragma once
// A test whose subject is missing (an optional dependency not found, a binary
// not built) must never pass. Catch2 v2 has no SKIP, so such a test fails with
// the marker below, and CTest (SKIP_REGULAR_EXPRESSION in tests/CMakeLists.txt)
// reports it as skipped. Run directly, it is a failure.
//
//   TEST_CASE("...") { KGTEST_SKIP("Orocos KDL not found at configure time"); }

#include <catch2/catch.hpp>

#define KGTEST_SKIP(reason) FAIL("KINEGRAD_TEST_SKIPPED: " << reason)
