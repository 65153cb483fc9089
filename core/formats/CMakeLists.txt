# crirl_formats: file formats shared by the client (CLI) and the server:
# trajectory / feature CSV readers on one lexer, result and reward-model
# JSON, SVG plots. Depends only on the math's types.
add_library(crirl_formats STATIC
  continuous_csv.cc
  csv.cc
  result_json.cc
  reward_model_json.cc
  svg_plot.cc)
target_link_libraries(crirl_formats PUBLIC crirl_core nlohmann_json::nlohmann_json
  absl::status absl::statusor absl::strings PRIVATE absl::str_format)
