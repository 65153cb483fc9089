# The core tiers, each its own target; links only point down:
#   crirl_core (CR-IRL math) <- crirl_envs <- crirl_eval <- crirl_experiments
#   crirl_core <- crirl_baselines <- crirl_experiments
#   crirl_core <- crirl_formats (file formats, used by client and server)
# tests/layering_test.sh fails when a file includes a header of a tier that
# its target does not depend on (the arrows above).

# crirl_core: the CR-IRL math (Alg. 4.1), finite and continuous. Eigen and
# abseil status/strings, nanoflann (headers) for kNN, DSDP for the exact
# SDP criteria (TR-opt / ME-opt), KLU and UMFPACK (SuiteSparse) for the
# sparse LU of the ECO-R projector. No I/O, threads, logging or protobuf; the one
# exception is abandonable_call.cc, which runs an uninterruptible library call
# (the projector's sparse LU) on a thread so that a cancel returns at once
# (reason at the top of abandonable_call.h).
find_path(DSDP_INCLUDE_DIR dsdp5.h PATH_SUFFIXES dsdp REQUIRED)
find_library(DSDP_LIBRARY dsdp REQUIRED)
find_path(UMFPACK_INCLUDE_DIR umfpack.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(UMFPACK_LIBRARY umfpack REQUIRED)
find_path(KLU_INCLUDE_DIR klu.h PATH_SUFFIXES suitesparse REQUIRED)
# KLU and BTF statically: their runtime packages are not in the deploy image
# (deploy/install-deps.sh), AMD / COLAMD / SuiteSparse_config come with UMFPACK.
find_library(KLU_LIBRARY NAMES libklu.a klu REQUIRED)
find_library(BTF_LIBRARY NAMES libbtf.a btf REQUIRED)
find_library(AMD_LIBRARY amd REQUIRED)
find_library(COLAMD_LIBRARY colamd REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
find_package(BLAS REQUIRED)
find_package(LAPACK REQUIRED)
add_library(crirl_core STATIC
  abandonable_call.cc
  behavioral_cloning.cc
  boltzmann_policy.cc
  continuous_crirl.cc
  continuous_dataset.cc
  crirl.cc
  eco_q.cc
  eco_r.cc
  eco_r_projector.cc
  expert_policy.cc
  extreme_eigenvalues.cc
  finite_mdp.cc
  gaussian_policy.cc
  generalization.cc
  hessian_subspace.cc
  knn_reward.cc
  knn_search.cc
  policy_hessian.cc
  reward_completion.cc
  reward_selection.cc
  sdp_criteria.cc
  trajectory.cc
  visited_pairs.cc)
target_include_directories(crirl_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_core
  PUBLIC Eigen3::Eigen absl::status absl::statusor absl::strings
  PRIVATE absl::str_format absl::synchronization absl::time Threads::Threads ${DSDP_LIBRARY} ${UMFPACK_LIBRARY}
  ${KLU_LIBRARY} ${BTF_LIBRARY} ${AMD_LIBRARY} ${COLAMD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY} ${LAPACK_LIBRARIES} ${BLAS_LIBRARIES})
target_include_directories(crirl_core SYSTEM PRIVATE ${DSDP_INCLUDE_DIR} ${UMFPACK_INCLUDE_DIR}
  ${KLU_INCLUDE_DIR})

add_subdirectory(envs)
add_subdirectory(baselines)
add_subdirectory(eval)
add_subdirectory(experiments)
add_subdirectory(formats)
