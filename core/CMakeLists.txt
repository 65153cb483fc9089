# crirl_core: the CR-IRL math. Links Eigen and abseil (status/strings), plus two
# numerical solvers from Debian: DSDP (semidefinite programs, TR-opt/ME-opt)
# and GLPK (linear programs, LPAL).
file(GLOB CRIRL_CORE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/envs/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/eval/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/baselines/*.cc)
find_path(DSDP_INCLUDE_DIR dsdp5.h PATH_SUFFIXES dsdp REQUIRED)
find_library(DSDP_LIBRARY dsdp REQUIRED)
find_path(GLPK_INCLUDE_DIR glpk.h REQUIRED)
find_library(GLPK_LIBRARY glpk REQUIRED)
find_package(BLAS REQUIRED)
find_package(LAPACK REQUIRED)
add_library(crirl_core STATIC ${CRIRL_CORE_SOURCES})
target_include_directories(crirl_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_core
  PUBLIC Eigen3::Eigen absl::status absl::statusor absl::strings
  PRIVATE absl::str_format ${DSDP_LIBRARY} ${GLPK_LIBRARY} ${LAPACK_LIBRARIES} ${BLAS_LIBRARIES})
target_include_directories(crirl_core SYSTEM PRIVATE ${DSDP_INCLUDE_DIR} ${GLPK_INCLUDE_DIR})
add_subdirectory(formats)
