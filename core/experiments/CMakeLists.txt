# crirl_experiments: the thesis's chapter-5 experiment drivers (Taxi, LQG,
# Car on the Hill): CR-IRL and the baselines through the evaluator.
add_library(crirl_experiments STATIC
  experiments.cc)
target_link_libraries(crirl_experiments PUBLIC crirl_eval crirl_baselines crirl_envs crirl_core
  PRIVATE absl::str_format)
