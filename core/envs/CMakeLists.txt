# crirl_envs: Taxi, LQG and Car on the Hill (simulators, exact models, experts).
add_library(crirl_envs STATIC
  car_on_hill.cc
  lqg.cc
  taxi.cc
  taxi_expert.cc)
target_link_libraries(crirl_envs PUBLIC crirl_core PRIVATE absl::str_format)
