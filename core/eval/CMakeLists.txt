# crirl_eval: the forward-RL evaluator (REINFORCE / G(PO)MDP with Adam, FQI
# with extra-trees, metrics, GIRL) on the environments.
add_library(crirl_eval STATIC
  car_on_hill_fqi.cc
  evaluate.cc
  extra_trees.cc
  finite_policy_gradient.cc
  fqi.cc
  girl.cc
  lqg_policy_gradient.cc
  metrics.cc
  policy_gradient.cc
  simplex_qp.cc)
target_link_libraries(crirl_eval PUBLIC crirl_envs crirl_core PRIVATE absl::str_format)
