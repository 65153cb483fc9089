# The core tiers, each its own target; links only point down:
#   crirl_core (CR-IRL math) <- crirl_envs <- crirl_eval <- crirl_experiments
#   crirl_core <- crirl_baselines <- crirl_experiments
#   crirl_core <- crirl_formats (file formats, used by client and server)
# tests/architecture/layering_test.py (CTest architecture.layering) fails when
# a file includes a header of a tier that its target does not depend on (the
# arrows above, and inside crirl_core: base <- linalg, finite <- steps <-
# continuous, docs/architecture.md).

# crirl_core: the CR-IRL math (Alg. 4.1), finite and continuous, by folder:
#   crirl.{h,cc}  the finite driver (SolveFinite) and the table of Alg. 4.1's
#                 steps and their files
#   base/         the Eigen vocabulary, status macros, progress callback,
#                 option checks, enum names, abandonable calls
#   linalg/       the projector's sparse LU back ends (KLU, UMFPACK, Eigen) and
#                 SCC search, the DSDP adapter, extreme eigenvalues (Lanczos),
#                 the blocked pivoted QR, thin Q and triangular inverse
#   finite/       finite data, the eps-Boltzmann policy, visited pairs D, MDPs
#   steps/        the steps of Alg. 4.1 (BC, ECO-Q, ECO-R and its projector,
#                 Hessians, selection, SDP criteria, completion) and the
#                 shared solve summary
#   continuous/   continuous data, Gaussian policies, the continuous driver
#                 (SolveContinuous), the kNN search and reward model
# Links Eigen and abseil status/strings (public), nanoflann (headers) for kNN,
# DSDP for the exact SDP criteria (TR-opt / ME-opt), KLU and UMFPACK
# (SuiteSparse) for the projector's sparse LU, LAPACK/BLAS, absl
# synchronization and Threads (private). No I/O, gRPC, protobuf or logging.
# Threads: base/abandonable_call.cc runs an uninterruptible library call (a
# sparse LU, an SVD or eigendecomposition, a DSDP solve, a kNN build) on a
# thread of its own so that a cancel returns at once (reason at the top of
# base/abandonable_call.h, whose absl::Mutex hands the result back);
# linalg/dsdp.cc serialises solves around DSDP's process-wide state;
# base/thread_executor.cc is the thread pool a caller may hand the bootstrap
# (the solvers never start it themselves).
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
  crirl.cc
  base/abandonable_call.cc
  base/thread_executor.cc
  linalg/dsdp.cc
  linalg/extreme_eigenvalues.cc
  linalg/pivoted_qr.cc
  linalg/triangular_inverse.cc
  linalg/sparse_lu.cc
  linalg/strongly_connected_components.cc
  finite/boltzmann_policy.cc
  finite/finite_mdp.cc
  finite/trajectory.cc
  finite/visited_pairs.cc
  steps/behavioral_cloning.cc
  steps/bootstrap.cc
  steps/eco_q.cc
  steps/eco_r.cc
  steps/eco_r_projector.cc
  steps/expert_policy.cc
  steps/generalization.cc
  steps/hessian_subspace.cc
  steps/policy_hessian.cc
  steps/reward_completion.cc
  steps/reward_selection.cc
  steps/sdp_criteria.cc
  steps/summary.cc
  continuous/continuous_bootstrap.cc
  continuous/continuous_crirl.cc
  continuous/value_averaging.cc
  continuous/continuous_dataset.cc
  continuous/gaussian_policy.cc
  continuous/absorbing_reward.cc
  continuous/knn_reward.cc
  continuous/knn_search.cc
  continuous/rbf_policy_options.cc)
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
add_subdirectory(figures)
