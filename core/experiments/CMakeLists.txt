# crirl_experiments: the thesis's chapter-5 experiment drivers (Taxi, LQG,
# Car on the Hill, the LQG V-estimate study): CR-IRL and the baselines
# through the evaluator. One file per experiment; experiment_common.* holds
# what they share.
add_library(crirl_experiments STATIC
  car_experiment.cc
  experiment_common.cc
  experiments.cc
  lqg_experiment.cc
  lqg_value_study.cc
  taxi_experiment.cc)
target_link_libraries(crirl_experiments PUBLIC crirl_eval crirl_baselines crirl_envs crirl_core
  PRIVATE absl::str_format)
