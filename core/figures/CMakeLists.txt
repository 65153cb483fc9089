# crirl_figures: the reward and diagnostics pictures drawn from a result
# (Taxi reward maps, state x action heat maps, kNN reward surfaces, the
# ECO-Q / Hessian spectra), as SVG text through crirl_formats' writers. One
# place for both `crirl plot` (client/cli/plot.cc) and the web view's SVG
# endpoint (server/http/reward_svg.cc), so the two draw the same picture.
# Links the Taxi environment for its state encoding only.
add_library(crirl_figures STATIC reward_figures.cc)
target_include_directories(crirl_figures PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_figures PUBLIC crirl_formats crirl_envs crirl_core absl::status
  absl::statusor absl::strings)
