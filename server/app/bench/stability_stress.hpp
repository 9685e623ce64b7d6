#pragma once
// The stability suite's random stress run (stability_stress.cpp).

#include "suites.hpp"

namespace drape::bench {

// Runs the random scenes in auto-substep mode and their controls, and adds their table
// (stability_stress), checks and figures ("stress") to result.
void stability_stress(const BenchOptions& options, SuiteResult& result);

}  // namespace drape::bench
