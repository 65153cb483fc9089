# crirl_client: the C++ client library (StatusOr API over the gRPC stubs).
add_library(crirl_client STATIC lib/client.cc)
target_include_directories(crirl_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_client PUBLIC crirl_proto crirl_core gRPC::grpc++
  PRIVATE crirl_convert)

# The CLI units every command group shares, with their own unit tests
# (tests/client/cli): the exit-code table, wire values and results as text
# (wire_text, result_output), the trajectory input flags of every command
# that reads trajectories (trajectory_input), the connection flags of every
# command that talks to a server (cli/remote_flags.h) and the solver flags of `solve`,
# `submit` and `run`, declared once (cli/spec_flags.h: a wire JobSpec,
# resolved with the server's conversion).
add_library(crirl_cli_base STATIC cli/exit_codes.cc cli/remote_flags.cc cli/result_output.cc
  cli/spec_flags.cc cli/trajectory_input.cc cli/wire_text.cc)
target_include_directories(crirl_cli_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_cli_base PUBLIC crirl_client crirl_proto crirl_convert crirl_formats
  crirl_core CLI11::CLI11)

# The run cache of `crirl experiment --resume` (cli/run_cache.h), its own
# unit so that tests/client/cli tests it without linking every command.
add_library(crirl_cli_run_cache STATIC cli/run_cache.cc)
target_include_directories(crirl_cli_run_cache PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_cli_run_cache PUBLIC crirl_experiments crirl_eval crirl_formats crirl_core)

# The `crirl` subcommands, compiled once for both executables (crirl and
# crirl-eval). In-process solving, generators, the evaluator and the
# experiments run here, so the CLI links every core tier; the server does not.
add_library(crirl_cli_commands OBJECT
  cli/continuous.cc
  cli/data.cc
  cli/eval.cc
  cli/experiment.cc
  cli/plot.cc
  cli/remote.cc
  cli/remote_runner.cc
  cli/solve.cc
  cli/taxi.cc
  )
target_link_libraries(crirl_cli_commands PUBLIC crirl_cli_base crirl_cli_run_cache crirl_client crirl_convert crirl_figures crirl_formats
  crirl_experiments crirl_eval crirl_baselines crirl_envs crirl_core CLI11::CLI11)
# `crirl plot --format png|pdf` (core/formats/svg_render.h): only the CLI loads librsvg + cairo.
target_link_libraries(crirl_cli_commands PUBLIC crirl_svg_render)

add_executable(crirl cli/main.cc)
target_link_libraries(crirl PRIVATE crirl_cli_commands)
target_compile_definitions(crirl PRIVATE CRIRL_VERSION="${PROJECT_VERSION}")
# crirl-eval: the same program with `eval` implied (client/cli/eval.h).
add_executable(crirl-eval cli/main.cc)
target_compile_definitions(crirl-eval PRIVATE CRIRL_IMPLIED_SUBCOMMAND="eval")
target_link_libraries(crirl-eval PRIVATE crirl_cli_commands)
target_compile_definitions(crirl-eval PRIVATE CRIRL_VERSION="${PROJECT_VERSION}")

# Sample clients.
foreach(name continuous_remote taxi_remote)
  add_executable(${name} examples/${name}.cc)
  target_link_libraries(${name} PRIVATE crirl_client crirl_envs crirl_core)
endforeach()

# The Python client package (client/python), stubs in the build tree.
add_subdirectory(python)
