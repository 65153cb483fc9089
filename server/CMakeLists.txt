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

# crirl_http: the web view (--http-listen): libmicrohttpd listener (HTTPS by
# GnuTLS; Debian 12's civetweb cannot load OpenSSL 3), the JSON API
# over the gRPC server's in-process channel, the pages compiled into the
# binary (embed_assets.cmake turns http/assets/* into a .cc), the SVG
# pictures of core/figures. No include of the service: it talks gRPC.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CRIRL_MHD REQUIRED IMPORTED_TARGET libmicrohttpd)
# The two HTML pages share one shell, http/assets/page.html.in (head, header,
# sign-in form): crirl_http_page writes NAME.html into the build tree from it,
# with the page's title, subtitle and script, and http/assets/NAME.main.html
# as the content of its <main>.
function(crirl_http_page name title subtitle script)
  set(main_file ${CMAKE_CURRENT_SOURCE_DIR}/http/assets/${name}.main.html)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${main_file})
  file(READ ${main_file} PAGE_MAIN)
  set(PAGE_TITLE "${title}")
  set(PAGE_SUBTITLE "${subtitle}")
  set(PAGE_SCRIPT "${script}")
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/http/assets/page.html.in
                 ${CMAKE_CURRENT_BINARY_DIR}/http/assets/${name}.html @ONLY)
endfunction()
crirl_http_page(index "crirl jobs" "CR-IRL jobs" index.js)
crirl_http_page(job "crirl job" "job" job.js)
set(CRIRL_HTTP_ASSETS
  ${CMAKE_CURRENT_SOURCE_DIR}/http/assets/app.css
  ${CMAKE_CURRENT_SOURCE_DIR}/http/assets/common.js
  ${CMAKE_CURRENT_BINARY_DIR}/http/assets/index.html
  ${CMAKE_CURRENT_SOURCE_DIR}/http/assets/index.js
  ${CMAKE_CURRENT_BINARY_DIR}/http/assets/job.html
  ${CMAKE_CURRENT_SOURCE_DIR}/http/assets/job.js)
# "|"-separated: a ";" list would be split into separate arguments.
list(JOIN CRIRL_HTTP_ASSETS "|" CRIRL_HTTP_ASSET_ARG)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/http/static_assets_data.cc
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/http
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/http/static_assets_data.cc
          "-DASSETS=${CRIRL_HTTP_ASSET_ARG}" -P ${CMAKE_CURRENT_SOURCE_DIR}/http/embed_assets.cmake
  DEPENDS ${CRIRL_HTTP_ASSETS} ${CMAKE_CURRENT_SOURCE_DIR}/http/embed_assets.cmake
  COMMENT "Embedding the web view's assets" VERBATIM)
add_library(crirl_http STATIC
  http/http_response.cc
  http/http_server.cc
  http/json_api.cc
  http/reproduce_command.cc
  http/reward_svg.cc
  http/static_pages.cc
  ${CMAKE_CURRENT_BINARY_DIR}/http/static_assets_data.cc)
target_include_directories(crirl_http PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_http PUBLIC crirl_proto gRPC::grpc++ absl::status absl::statusor
  PRIVATE crirl_convert crirl_figures crirl_formats crirl_core nlohmann_json::nlohmann_json
  absl::strings PkgConfig::CRIRL_MHD)

# crirl_server_lib: the one server assembly (server.h: job manager ->
# service -> gRPC with health, reflection, SO_REUSEPORT off, the parse-
# failure interceptor), used by main.cc and every test harness, and the
# flag table with its kebab-case parser (server_flags.h).
add_library(crirl_server_lib STATIC server.cc server_flags.cc)
target_include_directories(crirl_server_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_server_lib PUBLIC crirl_service crirl_jobs crirl_http gRPC::grpc++
  gRPC::grpc++_reflection absl::flags absl::flags_reflection absl::time OpenSSL::Crypto)

add_executable(crirl_server main.cc)
target_link_libraries(crirl_server PRIVATE crirl_server_lib crirl_service crirl_jobs crirl_metrics
  absl::flags absl::flags_reflection absl::flags_parse absl::time spdlog::spdlog)
target_compile_definitions(crirl_server PRIVATE CRIRL_VERSION="${PROJECT_VERSION}")
