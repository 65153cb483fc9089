include(GoogleTest)

# Test support (tests/support/): status matchers, temp dirs, the Taxi
# fixture, job-store fakes and decorators, a real server on 127.0.0.1:0.
add_library(crirl_test_support INTERFACE)
target_include_directories(crirl_test_support INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_test_support INTERFACE GTest::gmock absl::status absl::statusor)

add_library(crirl_test_support_data STATIC support/taxi_fixture.cc)
target_link_libraries(crirl_test_support_data PUBLIC crirl_test_support crirl_convert crirl_envs
  crirl_core GTest::gtest)

add_library(crirl_test_support_server STATIC support/fake_job_store.cc support/test_server.cc)
target_link_libraries(crirl_test_support_server PUBLIC crirl_test_support_data crirl_service
  crirl_jobs crirl_client GTest::gtest)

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
crirl_add_tests(core/eval LIBS crirl_eval crirl_envs crirl_core)
crirl_add_tests(core/baselines LIBS crirl_baselines crirl_envs crirl_core)
crirl_add_tests(core/experiments LIBS crirl_experiments)
crirl_add_tests(core/formats LIBS crirl_formats crirl_envs crirl_core)
crirl_add_tests(proto/convert LIBS crirl_convert crirl_formats crirl_test_support_data)
crirl_add_tests(server/jobs POSTGRES LIBS crirl_jobs crirl_test_support_server)
# Real server on 127.0.0.1:0 driven through the C++ client library.
crirl_add_tests(integration LIBS crirl_test_support_server crirl_envs)

# The tiers of docs/architecture.md: no file includes a header of a tier its
# target does not depend on.
add_test(NAME architecture.layering
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/architecture/layering_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(architecture.layering PROPERTIES LABELS architecture)

# End-to-end CLI tests on real files (exit codes and messages).
add_test(NAME integration.cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_test.sh
  $<TARGET_FILE:crirl>)
set_tests_properties(integration.cli PROPERTIES LABELS integration)
# Real server binary on port 0, driven by the crirl CLI (remote subcommands).
add_test(NAME integration.remote_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/remote_cli_test.sh
  $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
set_tests_properties(integration.remote_cli PROPERTIES LABELS integration TIMEOUT 300)
# SIGKILL mid-job, restart on the same store: every job resumes and matches an uninterrupted run.
add_test(NAME integration.restart COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/restart_test.sh
  $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
set_tests_properties(integration.restart PROPERTIES LABELS integration TIMEOUT 300)
# Python client (stubs generated at test time with protoc + grpc_python_plugin).
add_test(NAME integration.python_client COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/python_client_test.sh
  ${PROJECT_SOURCE_DIR}/proto $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
set_tests_properties(integration.python_client PROPERTIES LABELS integration TIMEOUT 120)
# Server flags: --help, --version, kebab-case with snake_case aliases, exit 2 on bad flags.
add_test(NAME integration.server_flags COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/server_flags_test.sh
  $<TARGET_FILE:crirl_server> ${PROJECT_VERSION})
set_tests_properties(integration.server_flags PROPERTIES LABELS integration TIMEOUT 60)
# The crirl Python package (client/python): offline pip install, readers, Client on a real server.
if(TARGET crirl_python)
  add_test(NAME integration.python_package COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/python_package_test.sh
    ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/client/python $<TARGET_FILE:crirl_server>)
  set_tests_properties(integration.python_package PROPERTIES LABELS integration TIMEOUT 300)
endif()
# Continuous data through upload/run/submit/result --model/reward eval --job; store management.
add_test(NAME integration.continuous_remote_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/continuous_remote_cli_test.sh
  $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
set_tests_properties(integration.continuous_remote_cli PROPERTIES LABELS integration TIMEOUT 300)
# Trajectory formats through the CLI (convert, solve on HDF5/npz/JSONL, --column, broken files, plot).
add_test(NAME integration.formats_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/formats_cli_test.sh
  $<TARGET_FILE:crirl> ${PROJECT_SOURCE_DIR})
set_tests_properties(integration.formats_cli PROPERTIES LABELS integration TIMEOUT 300)
# Uploads over 4 MiB (chunked) and the --max-dataset-mb limit.
add_test(NAME integration.large_upload COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/large_upload_test.sh
  $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
set_tests_properties(integration.large_upload PROPERTIES LABELS integration TIMEOUT 300)
# One server per port (no SO_REUSEPORT) and the Prometheus /metrics endpoint.
add_test(NAME integration.ports_metrics COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/ports_metrics_test.sh
  $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
set_tests_properties(integration.ports_metrics PROPERTIES LABELS integration TIMEOUT 300)
# Replicas on one PostgreSQL: kill -9 of one of two during 20 jobs; a
# partitioned replica whose lease expired does not overwrite the takeover.
add_test(NAME integration.replicas COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/replicas_test.sh
  $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server> ${CMAKE_CURRENT_SOURCE_DIR}/support/postgres.sh
  ${CRIRL_PG_STATE_DIR})
# RUN_SERIAL: it runs PostgreSQL and three servers on 2 s leases; alone it
# keeps the lease timing away from other tests' CPU load. (Its jobs are tr-heu
# so that a job outlasts its submission: the cause of "replica A never ran a
# job", see docs/operations.md.)
set_tests_properties(integration.replicas PROPERTIES LABELS "integration;postgres" TIMEOUT 900 RUN_SERIAL TRUE
  FIXTURES_REQUIRED postgres SKIP_RETURN_CODE 77)
# Continuous CLI end to end: lqg generate -> solve -> reward eval --model.
add_test(NAME integration.continuous_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/continuous_cli_test.sh
  $<TARGET_FILE:crirl>)
set_tests_properties(integration.continuous_cli PROPERTIES LABELS integration TIMEOUT 300)
# Thesis chapter-5 experiments (--quick) and the evaluator on server jobs.
add_test(NAME integration.experiment COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/experiment_test.sh
  $<TARGET_FILE:crirl>)
set_tests_properties(integration.experiment PROPERTIES LABELS integration TIMEOUT 1500)
add_test(NAME integration.eval_remote COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/eval_remote_test.sh
  $<TARGET_FILE:crirl> $<TARGET_FILE:crirl-eval> $<TARGET_FILE:crirl_server> $<TARGET_FILE:continuous_remote>)
set_tests_properties(integration.eval_remote PROPERTIES LABELS integration TIMEOUT 300)
