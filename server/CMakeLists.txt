# Layers: core <- jobs <- service <- server (enforced by these links).
file(GLOB CRIRL_JOBS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/jobs/*.cc)
if(CRIRL_JOBS_SOURCES)
  add_library(crirl_jobs STATIC ${CRIRL_JOBS_SOURCES})
  target_include_directories(crirl_jobs PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(crirl_jobs PUBLIC crirl_convert crirl_proto crirl_core
    absl::synchronization absl::time SQLite::SQLite3 Threads::Threads spdlog::spdlog)
endif()

file(GLOB CRIRL_SERVICE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/service/*.cc)
if(CRIRL_SERVICE_SOURCES)
  add_library(crirl_service STATIC ${CRIRL_SERVICE_SOURCES})
  target_include_directories(crirl_service PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(crirl_service PUBLIC crirl_jobs crirl_proto gRPC::grpc++
    gRPC::grpc++_reflection spdlog::spdlog OpenSSL::Crypto)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cc)
  add_executable(crirl_server main.cc)
  target_link_libraries(crirl_server PRIVATE crirl_service crirl_jobs absl::flags
    absl::flags_parse absl::time spdlog::spdlog)
endif()
