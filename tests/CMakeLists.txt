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
function(crirl_add_tests layer)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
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
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${prefix})
  endforeach()
endfunction()

crirl_add_tests(core LIBS crirl_core crirl_envs)
crirl_add_tests(core/eval LIBS crirl_eval crirl_envs crirl_core)
crirl_add_tests(core/baselines LIBS crirl_baselines crirl_envs crirl_core)
crirl_add_tests(core/experiments LIBS crirl_experiments)
crirl_add_tests(core/formats LIBS crirl_formats crirl_envs crirl_core)
crirl_add_tests(proto/convert LIBS crirl_convert crirl_formats crirl_test_support_data)
crirl_add_tests(server/jobs LIBS crirl_jobs crirl_test_support_server)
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
# Uploads over 4 MiB (chunked) and the --max_dataset_mb limit.
add_test(NAME integration.large_upload COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/large_upload_test.sh
  $<TARGET_FILE:crirl> $<TARGET_FILE:crirl_server>)
set_tests_properties(integration.large_upload PROPERTIES LABELS integration TIMEOUT 300)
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
