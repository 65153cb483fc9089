#!/usr/bin/env bash
# Builds crirl with AddressSanitizer + UndefinedBehaviorSanitizer in
# build-sanitize/ (CMake option CRIRL_SANITIZE) and runs the job-layer and
# service tests under it: the store, the job manager, the server over
# loopback, the security tests and the fuzz test. Any sanitizer report fails
# the run (halt_on_error). Takes long on 2 cores (a full Debug-ish build of
# core + server + tests): not part of CI, see docs/operations.md.
#   deploy/sanitize.sh [extra ctest -R regex]
set -euo pipefail
cd "$(dirname "$0")/.."
build=build-sanitize
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCRIRL_SANITIZE=ON \
  -DCRIRL_BUILD_BENCHMARKS=OFF ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER}
targets=(server_jobs_sqlite_job_store_test server_jobs_job_manager_test
         integration_server_test integration_secure_server_test integration_fuzz_test)
cmake --build "$build" -j "$(nproc)" --target "${targets[@]}"
export ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:abort_on_error=0
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
# gRPC's own threads outlive some tests' statics; LeakSanitizer suppressions
# for third-party allocations live in deploy/lsan.supp.
export LSAN_OPTIONS=suppressions=$PWD/deploy/lsan.supp
regex="${1:-^(server_jobs|integration_server|integration_secure|integration_fuzz)}"
ctest --test-dir "$build" -R "$regex" --output-on-failure -j 2
