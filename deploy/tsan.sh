#!/usr/bin/env bash
# Builds crirl with ThreadSanitizer in build-tsan/ and runs the job-layer and
# service tests under it: the stores, the job manager, the reward evaluator,
# the service pieces, the server over loopback, the security, upload-stream
# and fuzz tests, and the abandonable calls the job workers use. Any TSan
# report (or failed test) fails its binary (halt_on_error). Too long for CI
# (an instrumented abseil plus core + server + tests on 2 cores): see
# docs/operations.md.
#   deploy/tsan.sh [regex of test binaries to run]
#
# Why an instrumented abseil: Debian's libabsl20220623 is built without TSan,
# and absl::Mutex (which gRPC 1.51 also uses for its gpr_mu/grpc_core::Mutex,
# GPR_ABSEIL_SYNC) synchronises with its own futex and spin code, not with
# pthread, so TSan cannot see its lock/unlock and reports every
# ABSL_GUARDED_BY access as a race. This script builds the same abseil
# release (20220623.1) as shared libraries with -fsanitize=thread into
# $ABSL_TSAN_PREFIX (default /opt/absl-tsan), with Debian's SONAMEs
# (libabsl_*.so.20220623) and Debian's absl/base/options.h (inline namespace
# debian3, absl::string_view etc. not aliased to std, hardened), so it is
# ABI-identical to the system library; the tests then run with
# LD_LIBRARY_PATH on it, and both our code and Debian's libgrpc load the
# instrumented copy (checked with ldd before the run).
# The abseil source: $ABSL_SRC (an unpacked abseil-cpp 20220623.1 tree) or,
# when unset, the release tarball from GitHub.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
build=build-tsan
prefix=${ABSL_TSAN_PREFIX:-/opt/absl-tsan}
absl_version=20220623.1
absl_soversion=20220623
tsan_flags="-fsanitize=thread -fno-omit-frame-pointer"

# --- 1. abseil 20220623.1 with TSan, Debian's ABI -------------------------
debian_absl=$(dpkg-query -W -f='${Version}' libabsl20220623 2>/dev/null || true)
case "$debian_absl" in
  "$absl_version"-*) ;;
  *) echo "tsan.sh: expected Debian's libabsl20220623 $absl_version-*, found '${debian_absl:-none}'" >&2
     exit 1 ;;
esac
if [ ! -e "$prefix/lib/libabsl_synchronization.so.$absl_soversion" ]; then
  work=$root/$build/absl
  rm -rf "$work/src"
  mkdir -p "$work/src"
  if [ -n "${ABSL_SRC:-}" ]; then
    cp -a "$ABSL_SRC/." "$work/src/"
  else
    curl -fsSL "https://github.com/abseil/abseil-cpp/archive/refs/tags/$absl_version.tar.gz" |
      tar -xz -C "$work/src" --strip-components=1
  fi
  if [ "$(grep '^#define ABSL_LTS_RELEASE' "$work/src/absl/base/config.h")" != \
       "$(grep '^#define ABSL_LTS_RELEASE' /usr/include/absl/base/config.h)" ]; then
    echo "tsan.sh: the abseil source is not the release Debian ships ($absl_version)" >&2
    exit 1
  fi
  # Debian's SONAME and options (upstream: SOVERSION 2206.0.0, options "2").
  sed -i "s/SOVERSION \"2206.0.0\"/SOVERSION \"$absl_soversion\"\n        VERSION \"$absl_soversion.0.0\"/" \
    "$work/src/CMake/AbseilHelpers.cmake"
  grep -q "SOVERSION \"$absl_soversion\"" "$work/src/CMake/AbseilHelpers.cmake"
  cp /usr/include/absl/base/options.h "$work/src/absl/base/options.h"
  cmake -S "$work/src" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DBUILD_SHARED_LIBS=ON -DBUILD_TESTING=OFF -DABSL_ENABLE_INSTALL=ON \
    -DABSL_PROPAGATE_CXX_STD=ON -DCMAKE_CXX_STANDARD=17 \
    -DCMAKE_C_COMPILER=gcc -DCMAKE_CXX_COMPILER=g++ \
    "-DCMAKE_CXX_FLAGS=$tsan_flags" "-DCMAKE_C_FLAGS=$tsan_flags" \
    -DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=thread \
    -DCMAKE_INSTALL_PREFIX="$prefix" -DCMAKE_INSTALL_LIBDIR=lib \
    ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER}
  nice -n 10 cmake --build "$work/build" -j "$(nproc)"
  cmake --install "$work/build"
fi
# Every system abseil library needs its instrumented twin.
for lib in /usr/lib/x86_64-linux-gnu/libabsl_*.so.$absl_soversion; do
  if [ ! -e "$prefix/lib/$(basename "$lib")" ]; then
    echo "tsan.sh: $prefix/lib lacks $(basename "$lib")" >&2
    exit 1
  fi
done

# --- 2. crirl with TSan ----------------------------------------------------
# Compiled against Debian's abseil headers (the same release and options.h)
# and linked against its libraries; the run swaps in the instrumented ones.
# -O1 -g1: line tables for the reports, and a shorter build than -O2 -g.
# One header changes a class layout under TSan: protobuf 3.21's map_field.h
# gives MapFieldBase two extra members (seq1_, seq2_) when __SANITIZE_THREAD__
# is defined, so instrumented code and Debian's uninstrumented libprotobuf
# disagree on every map field's layout (the upload handler crashed in
# Arena::Reset -> MapFieldBase::Destruct). A copy of the header with that
# block switched off, first on the include path, keeps Debian's layout.
shim=$root/$build/protobuf-abi
mkdir -p "$shim/google/protobuf"
sed 's@^#if defined(__SANITIZE_THREAD__) || defined(THREAD_SANITIZER)$@#if 0  // deploy/tsan.sh: the layout of Debian'"'"'s uninstrumented libprotobuf@' \
  /usr/include/google/protobuf/map_field.h > "$shim/google/protobuf/map_field.h.new"
if ! grep -q '^#if 0  // deploy/tsan.sh' "$shim/google/protobuf/map_field.h.new"; then
  echo "tsan.sh: /usr/include/google/protobuf/map_field.h has no TSan-only members to switch off (protobuf changed?)" >&2
  exit 1
fi
# Rewritten only when it changes, so that a rerun rebuilds nothing.
if ! cmp -s "$shim/google/protobuf/map_field.h.new" "$shim/google/protobuf/map_field.h"; then
  mv "$shim/google/protobuf/map_field.h.new" "$shim/google/protobuf/map_field.h"
else
  rm "$shim/google/protobuf/map_field.h.new"
fi
tsan_cxx_flags="-I$shim $tsan_flags"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCRIRL_BUILD_BENCHMARKS=OFF \
  -DCMAKE_C_COMPILER=gcc -DCMAKE_CXX_COMPILER=g++ \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
  "-DCMAKE_CXX_FLAGS=$tsan_cxx_flags" "-DCMAKE_C_FLAGS=$tsan_flags" \
  -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread -DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=thread \
  ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER} \
  ${CMAKE_C_COMPILER_LAUNCHER:+-DCMAKE_C_COMPILER_LAUNCHER=$CMAKE_C_COMPILER_LAUNCHER}
# core_base_abandonable_call_test: the threads a job abandons on cancel
# (core/base/abandonable_call.h), which the job workers use.
# server_jobs_job_memory_test is left out: it measures peak RSS against the
# memory estimate, which TSan's shadow memory makes meaningless.
targets=(server_jobs_sqlite_job_store_test server_jobs_job_store_contract_test
         server_jobs_job_manager_test server_jobs_reward_evaluator_test server_jobs_safe_log_test
         server_service_auth_test server_service_status_convert_test server_service_upload_stream_test
         server_metrics_prometheus_metrics_test server_server_test server_server_flags_test
         integration_server_test integration_secure_server_test integration_upload_stream_test
         integration_fuzz_test core_base_abandonable_call_test)
nice -n 10 cmake --build "$build" -j "$(nproc)" --target "${targets[@]}"
# Every object that includes map_field.h must have taken the copy.
if (cd "$build" && ninja -t deps) | grep -q '^ */usr/include/google/protobuf/map_field.h$'; then
  echo "tsan.sh: an object in $build includes Debian's map_field.h instead of $shim" >&2
  exit 1
fi

# --- 3. run ----------------------------------------------------------------
export LD_LIBRARY_PATH=$prefix/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
# Every libabsl a test binary loads, directly or through libgrpc, must come
# from $prefix; one uninstrumented copy would bring the false races back.
for t in "${targets[@]}"; do
  if ldd "$build/tests/$t" | grep 'libabsl_' | grep -v -q "$prefix/lib/"; then
    echo "tsan.sh: $t loads an abseil library outside $prefix:" >&2
    ldd "$build/tests/$t" | grep 'libabsl_' | grep -v "$prefix/lib/" >&2
    exit 1
  fi
done
# deploy/tsan.supp: third-party internals only, each entry with its reason.
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 history_size=4 print_suppressions=1 suppressions=$root/deploy/tsan.supp"
# Control run (deploy/tsan-probe.cc): a counter under an absl::Mutex must be
# clean (the instrumented abseil is in effect) and the same counter without
# the lock must be reported with the suppressions in force.
g++ -std=c++20 $tsan_flags -O1 -g1 deploy/tsan-probe.cc -o "$build/tsan-probe" -labsl_synchronization
if ! "$build/tsan-probe" locked; then
  echo "tsan.sh: TSan reports a race on a counter guarded by an absl::Mutex: the instrumented abseil is not in effect" >&2
  exit 1
fi
if "$build/tsan-probe" racy 2>/dev/null; then
  echo "tsan.sh: TSan missed a plain data race (deploy/tsan-probe.cc racy): check deploy/tsan.supp" >&2
  exit 1
fi
echo "control: a locked counter clean, an unlocked one reported"
# The contract tests' PostgreSQL half needs a server: the same throwaway one
# the CTest fixture starts (skipped with the reason when it cannot start).
export CRIRL_PG_STATE_DIR=$root/$build/test-postgres
bash tests/support/postgres.sh start "$CRIRL_PG_STATE_DIR" || true
trap 'bash tests/support/postgres.sh stop "$CRIRL_PG_STATE_DIR" || true' EXIT
# The binaries run directly (one process each, every test of the binary): a
# TSan report (exit 66) or a failed test fails its binary. $1 filters by name.
failed=()
ran=0
for t in "${targets[@]}"; do
  if [ -n "${1:-}" ] && [[ ! $t =~ $1 ]]; then continue; fi
  echo "== $t"
  ran=$((ran + 1))
  if ! nice -n 10 "$build/tests/$t" --gtest_brief=1; then failed+=("$t"); fi
done
if [ "${#failed[@]}" -gt 0 ]; then echo "FAILED under TSan: ${failed[*]}"; exit 1; fi
echo "all $ran binaries clean under TSan"
