include(GoogleTest)

# Test support (tests/support/): status matchers, temp dirs, the Taxi
# fixture, job-store decorators, a real server on 127.0.0.1:0.
add_library(crirl_test_support INTERFACE)
target_include_directories(crirl_test_support INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_test_support INTERFACE GTest::gmock absl::status absl::statusor)

add_library(crirl_test_support_data STATIC support/taxi_fixture.cc)
target_link_libraries(crirl_test_support_data PUBLIC crirl_test_support crirl_convert crirl_envs
  crirl_core GTest::gtest)

add_library(crirl_test_support_server STATIC support/test_server.cc)
target_link_libraries(crirl_test_support_server PUBLIC crirl_test_support_data crirl_server_lib
  crirl_service crirl_jobs crirl_client GTest::gtest)

# One binary per test file: tests/<layer>/<name>_test.cc -> <layer>_<name>_test.
# With POSTGRES, the tests need the fixture `postgres` (below) and find its
# server through CRIRL_PG_STATE_DIR (tests/support/pg_test_database.h).
function(crirl_add_tests layer)
  cmake_parse_arguments(ARG "POSTGRES" "" "LIBS" ${ARGN})
  file(GLOB files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*_test.cc)
  foreach(file ${files})
    get_filename_component(name ${file} NAME_WE)
    string(REPLACE "/" "_" prefix ${layer})
    set(target ${prefix}_${name})
    add_executable(${target} ${file})
    target_link_libraries(${target} PRIVATE ${ARG_LIBS} crirl_test_support GTest::gtest
      GTest::gtest_main GTest::gmock)
    target_compile_definitions(${target} PRIVATE
      CRIRL_BINARY_DIR="${PROJECT_BINARY_DIR}" CRIRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    if(ARG_POSTGRES)
      gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${prefix}
        FIXTURES_REQUIRED postgres ENVIRONMENT CRIRL_PG_STATE_DIR=${CRIRL_PG_STATE_DIR})
    else()
      gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${prefix})
    endif()
  endforeach()
endfunction()

# One throwaway PostgreSQL server for the whole run (initdb + pg_ctl as a
# non-root user, random port); tests that need it require the fixture.
set(CRIRL_PG_STATE_DIR ${PROJECT_BINARY_DIR}/test-postgres)
add_test(NAME postgres.start COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/postgres.sh start ${CRIRL_PG_STATE_DIR})
set_tests_properties(postgres.start PROPERTIES FIXTURES_SETUP postgres LABELS postgres TIMEOUT 180)
add_test(NAME postgres.stop COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/postgres.sh stop ${CRIRL_PG_STATE_DIR})
set_tests_properties(postgres.stop PROPERTIES FIXTURES_CLEANUP postgres LABELS postgres TIMEOUT 60)

crirl_add_tests(core LIBS crirl_core crirl_envs)
foreach(folder base linalg finite steps continuous)
  crirl_add_tests(core/${folder} LIBS crirl_core crirl_envs)
endforeach()
crirl_add_tests(core/envs LIBS crirl_envs crirl_core)
crirl_add_tests(core/eval LIBS crirl_eval crirl_envs crirl_core)
crirl_add_tests(core/baselines LIBS crirl_baselines crirl_envs crirl_core)
crirl_add_tests(core/experiments LIBS crirl_experiments)
crirl_add_tests(core/formats LIBS crirl_formats crirl_svg_render PkgConfig::CRIRL_RSVG crirl_envs crirl_core)
crirl_add_tests(core/figures LIBS crirl_figures crirl_formats crirl_envs crirl_core)
crirl_add_tests(proto/convert LIBS crirl_convert crirl_formats crirl_test_support_data)
crirl_add_tests(client/cli LIBS crirl_cli_base crirl_cli_run_cache crirl_test_support_data)
crirl_add_tests(server LIBS crirl_server_lib crirl_test_support_server)
crirl_add_tests(server/service LIBS crirl_service crirl_test_support_server)
crirl_add_tests(server/jobs POSTGRES LIBS crirl_jobs crirl_test_support_server)
crirl_add_tests(server/metrics LIBS crirl_metrics)
crirl_add_tests(server/http LIBS crirl_http crirl_test_support_server crirl_core)
# Real server on 127.0.0.1:0 driven through the C++ client library.
crirl_add_tests(integration LIBS crirl_test_support_server crirl_envs)

# The tiers of docs/architecture.md: no file includes a header of a tier its
# target does not depend on.
add_test(NAME architecture.layering
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/architecture/layering_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(architecture.layering PROPERTIES LABELS architecture)

# Abseil's lock annotations (ABSL_GUARDED_BY ...) checked by clang's
# -Wthread-safety -Werror=thread-safety over every translation unit that
# holds a lock, with its flags from compile_commands.json (GCC ignores them).
find_program(CRIRL_CLANGXX NAMES clang++ clang++-14 DOC "clang for the thread-safety check")
if(NOT CRIRL_CLANGXX)
  message(WARNING "clang++ not found (deploy/install-deps.sh installs it): "
                  "architecture.thread_safety will fail")
  set(CRIRL_CLANGXX clang++)
endif()
add_test(NAME architecture.thread_safety
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/architecture/thread_safety_test.py
          ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} ${CRIRL_CLANGXX})
set_tests_properties(architecture.thread_safety PROPERTIES LABELS architecture)

# An end-to-end script test: integration.<name> runs
# `bash integration/<name>_test.sh ARGS...`, label integration, TIMEOUT
# seconds when given (else CTest's default).
function(crirl_add_script_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "ARGS" ${ARGN})
  add_test(NAME integration.${name}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/${name}_test.sh ${ARG_ARGS})
  set_tests_properties(integration.${name} PROPERTIES LABELS integration)
  if(ARG_TIMEOUT)
    set_tests_properties(integration.${name} PROPERTIES TIMEOUT ${ARG_TIMEOUT})
  endif()
endfunction()

# End-to-end CLI tests on real files (exit codes and messages).
crirl_add_script_test(cli ARGS $<TARGET_FILE:crirl>)
# Real server binary on port 0, driven by the crirl CLI (remote subcommands).
crirl_add_script_test(remote_cli TIMEOUT 300 ARGS $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
# SIGKILL mid-job, restart on the same store: every job resumes and matches an uninterrupted run.
crirl_add_script_test(restart TIMEOUT 300 ARGS $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
# Server flags: --help, --version, kebab-case with snake_case aliases, exit 2 on bad flags.
crirl_add_script_test(server_flags TIMEOUT 60 ARGS $<TARGET_FILE:crirl_server> ${PROJECT_VERSION})
# --log-format json: every stderr line is JSON, libprotobuf and gRPC core included.
crirl_add_script_test(log_json TIMEOUT 120 ARGS $<TARGET_FILE:crirl_server>)
# A real full disk (SQLite on a 16 MiB tmpfs, root): checkpoints, the reserve, deletes, restart.
crirl_add_script_test(disk_full TIMEOUT 300 ARGS $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
# The crirl Python package (client/python): offline pip install, readers, Client on a real server.
if(TARGET crirl_python)
  # The raw gRPC stubs of the build tree's package against a real server.
  crirl_add_script_test(python_client TIMEOUT 120
    ARGS ${PROJECT_BINARY_DIR}/client/python $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
  crirl_add_script_test(python_package TIMEOUT 300
    ARGS ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/client/python $<TARGET_FILE:crirl_server>)
  # The package's pytest suite (tests/python): RewardModel against `crirl reward
  # eval`, the readers against the C++ readers on one table of bad files, the
  # client, wrappers, quickstart and README snippet on a real server. Debian's
  # interpreter: python3-pytest and python3-scipy are Debian packages.
  find_program(CRIRL_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT CRIRL_DEBIAN_PYTHON3)
    find_program(CRIRL_DEBIAN_PYTHON3 python3)
  endif()
  add_test(NAME python.pytest
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_BINARY_DIR}/client/python PYTHONDONTWRITEBYTECODE=1
            CRIRL_BIN=$<TARGET_FILE:crirl> CRIRL_SERVER=$<TARGET_FILE:crirl_server>
            CRIRL_SOURCE_DIR=${PROJECT_SOURCE_DIR}
            ${CRIRL_DEBIAN_PYTHON3} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python.pytest PROPERTIES LABELS "integration;python" TIMEOUT 900)
endif()
# Bootstrap intervals: in-process = remote bytes, reward eval intervals, the field-named limits.
crirl_add_script_test(bootstrap_cli TIMEOUT 600 ARGS $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
# The web view (issue 26) in headless Chromium driven by Selenium against a real
# crirl_server with --http-listen and tokens (tests/browser); Debian's
# chromium, chromium-driver and python3-selenium (deploy/install-deps.sh).
if(TARGET crirl_python AND EXISTS /usr/bin/chromedriver)
  add_test(NAME browser.selenium
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_BINARY_DIR}/client/python PYTHONDONTWRITEBYTECODE=1
            CRIRL_BIN=$<TARGET_FILE:crirl> CRIRL_SERVER=$<TARGET_FILE:crirl_server>
            ${CRIRL_DEBIAN_PYTHON3} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/browser)
  set_tests_properties(browser.selenium PROPERTIES LABELS "integration;browser" TIMEOUT 600)
endif()
# Continuous data through upload/run/submit/result --model/reward eval --job; store management.
crirl_add_script_test(continuous_remote_cli TIMEOUT 300
  ARGS $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
# Trajectory formats through the CLI (convert, solve on HDF5/npz/JSONL, --column, broken files, plot).
crirl_add_script_test(formats_cli TIMEOUT 300 ARGS $<TARGET_FILE:crirl> ${PROJECT_SOURCE_DIR})
# `crirl plot` on real solves and eval runs: Taxi map, surface, curves, --format png|pdf|svg.
crirl_add_script_test(plot_cli TIMEOUT 300 ARGS $<TARGET_FILE:crirl>)
# Uploads over 4 MiB (chunked) and the --max-dataset-mb limit.
crirl_add_script_test(large_upload TIMEOUT 300 ARGS $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
# One server per port (no SO_REUSEPORT) and the Prometheus /metrics endpoint.
crirl_add_script_test(ports_metrics TIMEOUT 300 ARGS $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
# Replicas on one PostgreSQL: kill -9 of one of two during 20 jobs; a
# partitioned replica whose lease expired does not overwrite the takeover.
crirl_add_script_test(replicas ARGS $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>
  ${CMAKE_CURRENT_SOURCE_DIR}/support/postgres.sh ${CRIRL_PG_STATE_DIR})
# RUN_SERIAL: it runs PostgreSQL and three servers on 2 s leases; alone it
# keeps the lease timing away from other tests' CPU load. (Its jobs are tr-heu
# so that a job outlasts its submission: the cause of "replica A never ran a
# job", see docs/operations.md.)
set_tests_properties(integration.replicas PROPERTIES LABELS "integration;postgres" TIMEOUT 900 RUN_SERIAL TRUE
  FIXTURES_REQUIRED postgres SKIP_RETURN_CODE 77)
# The connection flags over TLS: every remote command group, and the TLS failures named (exit 7).
crirl_add_script_test(tls_cli TIMEOUT 120 ARGS $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
# Continuous CLI end to end: lqg generate -> solve -> reward eval --model.
crirl_add_script_test(continuous_cli TIMEOUT 300 ARGS $<TARGET_FILE:crirl>)
# Thesis chapter-5 experiments (--quick) and the evaluator on server jobs.
crirl_add_script_test(experiment TIMEOUT 1500 ARGS $<TARGET_FILE:crirl>)
crirl_add_script_test(eval_remote TIMEOUT 300 ARGS $<TARGET_FILE:crirl> $<TARGET_FILE:crirl-eval>
  $<TARGET_FILE:crirl_server> $<TARGET_FILE:continuous_remote>)
