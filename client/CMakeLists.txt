# crirl_client_io: file formats (CSV in, JSON/CSV out) for the CLI. No gRPC.
file(GLOB CRIRL_CLIENT_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cc)
add_library(crirl_client_io STATIC ${CRIRL_CLIENT_IO_SOURCES})
target_include_directories(crirl_client_io PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_client_io PUBLIC crirl_core nlohmann_json::nlohmann_json
  absl::status absl::statusor absl::strings)

# crirl_client: C++ client library (StatusOr API over the gRPC stubs).
file(GLOB CRIRL_CLIENT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lib/*.cc)
if(CRIRL_CLIENT_SOURCES)
  add_library(crirl_client STATIC ${CRIRL_CLIENT_SOURCES})
  target_include_directories(crirl_client PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(crirl_client PUBLIC crirl_convert crirl_proto gRPC::grpc++)
  set(CRIRL_CLI_REMOTE crirl_client)
endif()

file(GLOB CRIRL_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
list(REMOVE_ITEM CRIRL_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cc)
if(CRIRL_CLI_SOURCES)
  # The subcommands, compiled once for both executables.
  add_library(crirl_cli_commands OBJECT ${CRIRL_CLI_SOURCES})
  target_link_libraries(crirl_cli_commands PUBLIC ${CRIRL_CLI_REMOTE} crirl_client_io crirl_core
    crirl_dataset_formats CLI11::CLI11)
  add_executable(crirl ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cc)
  target_link_libraries(crirl PRIVATE crirl_cli_commands)
  target_compile_definitions(crirl PRIVATE CRIRL_VERSION="${PROJECT_VERSION}")
  # crirl-eval: the same program with `eval` implied (client/cli/eval.h).
  add_executable(crirl-eval ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cc)
  target_compile_definitions(crirl-eval PRIVATE CRIRL_IMPLIED_SUBCOMMAND="eval")
  target_link_libraries(crirl-eval PRIVATE crirl_cli_commands)
  target_compile_definitions(crirl-eval PRIVATE CRIRL_VERSION="${PROJECT_VERSION}")
endif()

file(GLOB CRIRL_EXAMPLES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/examples/*.cc)
foreach(file ${CRIRL_EXAMPLES})
  get_filename_component(name ${file} NAME_WE)
  add_executable(${name} ${file})
  target_link_libraries(${name} PRIVATE crirl_client crirl_core)
endforeach()

# The Python client package (client/python), stubs in the build tree.
add_subdirectory(python)
