# Layers: core <- jobs <- service <- server (enforced by these links). The
# server links only what it runs: the CR-IRL math, the conversions and the
# file formats (summary JSON) -- not the environments, evaluator or
# baselines.

# crirl_jobs: job stores (SQLite, PostgreSQL), job manager (workers claiming
# from the store, leases, state machine), memory estimates at submit, reward
# evaluation on stored results. No gRPC.
add_library(crirl_jobs STATIC
  jobs/job_manager.cc
  jobs/job_run.cc
  jobs/job_solve.cc
  jobs/job_memory.cc
  jobs/job_store.cc
  jobs/lease_table.cc
  jobs/pg_connection.cc
  jobs/pg_job_store.cc
  jobs/pg_schema.cc
  jobs/reward_evaluator.cc
  jobs/sqlite_job_store.cc
  jobs/sqlite_statement.cc
  jobs/sqlite_store_file.cc)
target_include_directories(crirl_jobs PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_jobs PUBLIC crirl_convert crirl_proto crirl_core
  absl::synchronization absl::time SQLite::SQLite3 PkgConfig::PQXX Threads::Threads
  spdlog::spdlog)

# crirl_service: the gRPC handlers, bearer tokens, the parse-failure
# interceptor, the log format and the one status conversion.
add_library(crirl_service STATIC
  service/auth.cc
  service/crirl_service.cc
  service/log_format.cc
  service/rpc_interceptor.cc
  service/rpc_log.cc
  service/status_convert.cc
  service/stream_limits.cc
  service/upload_stream.cc)
target_include_directories(crirl_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_service PUBLIC crirl_jobs crirl_proto gRPC::grpc++
  gRPC::grpc++_reflection spdlog::spdlog OpenSSL::Crypto)

# crirl_metrics: the Prometheus implementation of the jobs / service metrics
# interfaces.
add_library(crirl_metrics STATIC metrics/prometheus_metrics.cc)
target_include_directories(crirl_metrics PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_metrics PUBLIC crirl_jobs crirl_service crirl_proto absl::status
  prometheus-cpp::core civetweb::civetweb-cpp)

# crirl_server_lib: the one server assembly (server.h: job manager ->
# service -> gRPC with health, reflection, SO_REUSEPORT off, the parse-
# failure interceptor), used by main.cc and every test harness, and the
# flag table with its kebab-case parser (server_flags.h).
add_library(crirl_server_lib STATIC server.cc server_flags.cc)
target_include_directories(crirl_server_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_server_lib PUBLIC crirl_service crirl_jobs gRPC::grpc++
  gRPC::grpc++_reflection absl::flags absl::flags_reflection absl::time OpenSSL::Crypto)

add_executable(crirl_server main.cc)
target_link_libraries(crirl_server PRIVATE crirl_server_lib crirl_service crirl_jobs crirl_metrics
  absl::flags absl::flags_reflection absl::flags_parse absl::time spdlog::spdlog)
target_compile_definitions(crirl_server PRIVATE CRIRL_VERSION="${PROJECT_VERSION}")
