# crirl_baselines: the IRL baselines of thesis ch. 5 (expert advantage,
# ME-IRL, LPAL on GLPK, PVF) and the estimated transition model they share.
find_path(GLPK_INCLUDE_DIR glpk.h REQUIRED)
find_library(GLPK_LIBRARY glpk REQUIRED)
add_library(crirl_baselines STATIC
  advantage.cc
  lpal.cc
  maxent_irl.cc
  pair_features.cc
  pvf.cc
  transition_model.cc)
target_link_libraries(crirl_baselines PUBLIC crirl_core PRIVATE absl::str_format ${GLPK_LIBRARY})
target_include_directories(crirl_baselines SYSTEM PRIVATE ${GLPK_INCLUDE_DIR})
