#!/usr/bin/env bash
# A longer fuzz run than the suite's (tests/integration/fuzz_test.cc):
#   deploy/fuzz.sh [PAYLOADS] [SEED]     (defaults 20000, 1)
# The test binary must be built: cmake --build build --target integration_fuzz_test
set -euo pipefail
cd "$(dirname "$0")/.."
CRIRL_FUZZ_PAYLOADS="${1:-20000}" CRIRL_FUZZ_SEED="${2:-1}" \
  build/tests/integration_fuzz_test --gtest_brief=1
