#!/usr/bin/env bash
# Builds crirl with AddressSanitizer + UndefinedBehaviorSanitizer in
# build-sanitize/ (CMake option CRIRL_SANITIZE) and runs the job-layer and
# service tests under it: the store, the job manager, the server over
# loopback, the security tests and the fuzz test. Any sanitizer report fails
# the run (halt_on_error). Takes long on 2 cores (a full Debug-ish build of
# core + server + tests): not part of CI, see docs/operations.md.
#   deploy/sanitize.sh [regex of test binaries to run]
set -euo pipefail
cd "$(dirname "$0")/.."
build=build-sanitize
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCRIRL_SANITIZE=ON \
  -DCRIRL_BUILD_BENCHMARKS=OFF ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER}
targets=(server_jobs_sqlite_job_store_test server_jobs_job_store_contract_test
         server_jobs_job_manager_test server_jobs_safe_log_test
         integration_server_test integration_secure_server_test integration_fuzz_test)
cmake --build "$build" -j "$(nproc)" --target "${targets[@]}"
export ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:abort_on_error=0
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
# gRPC's own threads outlive some tests' statics; LeakSanitizer suppressions
# for third-party allocations live in deploy/lsan.supp.
export LSAN_OPTIONS=suppressions=$PWD/deploy/lsan.supp
# The contract tests' PostgreSQL half needs a server: the same throwaway one
# the CTest fixture starts (skipped with the reason when it cannot start).
export CRIRL_PG_STATE_DIR=$PWD/$build/test-postgres
bash tests/support/postgres.sh start "$CRIRL_PG_STATE_DIR" || true
trap 'bash tests/support/postgres.sh stop "$CRIRL_PG_STATE_DIR" || true' EXIT
# The binaries run directly (one process each, every test of the binary):
# a sanitizer report fails its binary. $1 filters binaries by name.
failed=()
for t in "${targets[@]}"; do
  if [ -n "${1:-}" ] && [[ ! $t =~ $1 ]]; then continue; fi
  echo "== $t"
  if ! "$build/tests/$t" --gtest_brief=1; then failed+=("$t"); fi
done
if [ "${#failed[@]}" -gt 0 ]; then echo "FAILED under ASan/UBSan: ${failed[*]}"; exit 1; fi
echo "all ${#targets[@]} binaries clean under ASan/UBSan"
