# crirl_core: the CR-IRL math. Links only Eigen and abseil (status/strings).
file(GLOB CRIRL_CORE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/envs/*.cc)
add_library(crirl_core STATIC ${CRIRL_CORE_SOURCES})
target_include_directories(crirl_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_core
  PUBLIC Eigen3::Eigen absl::status absl::statusor absl::strings
  PRIVATE absl::str_format)
