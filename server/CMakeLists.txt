# Layers: core <- jobs <- service <- server (enforced by these links). The
# server links only what it runs: the CR-IRL math, the conversions and the
# file formats (summary JSON) -- not the environments, evaluator or
# baselines.

# crirl_jobs: job store (SQLite), job manager (queue, workers, state
# machine), memory estimates at submit, reward evaluation on stored results.
# No gRPC.
add_library(crirl_jobs STATIC
  jobs/job_manager.cc
  jobs/job_memory.cc
  jobs/reward_evaluator.cc
  jobs/sqlite_job_store.cc)
target_include_directories(crirl_jobs PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_jobs PUBLIC crirl_convert crirl_proto crirl_core
  absl::synchronization absl::time SQLite::SQLite3 Threads::Threads spdlog::spdlog)

# crirl_service: the gRPC handlers, bearer tokens, the parse-failure
# interceptor, the log format and the one status conversion.
add_library(crirl_service STATIC
  service/auth.cc
  service/crirl_service.cc
  service/log_format.cc
  service/rpc_interceptor.cc
  service/status_convert.cc)
target_include_directories(crirl_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_service PUBLIC crirl_jobs crirl_proto gRPC::grpc++
  gRPC::grpc++_reflection spdlog::spdlog OpenSSL::Crypto)

add_executable(crirl_server main.cc)
target_link_libraries(crirl_server PRIVATE crirl_service crirl_jobs absl::flags
  absl::flags_parse absl::time spdlog::spdlog)
