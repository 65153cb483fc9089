# crirl_dataset_formats: demonstrations in the field's formats (Minari / D4RL
# HDF5 via libhdf5, imitation's npz via libzip, JSONL, foreign CSV / TSV)
# behind one reader interface (dataset_reader.h). To be folded into
# crirl_formats with client/io.
# pkg-config: FindHDF5 try-compiles C (the project is CXX only) and Debian's
# libzip CMake config demands the zipcmp tools (package zipcmp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CRIRL_HDF5 REQUIRED IMPORTED_TARGET hdf5)
pkg_check_modules(CRIRL_LIBZIP REQUIRED IMPORTED_TARGET libzip)
add_library(crirl_dataset_formats STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/dataset_reader.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/episode_arrays.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/hdf5_dataset.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/jsonl_dataset.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/npy.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/npz_dataset.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/svg_heatmap.cc)
target_include_directories(crirl_dataset_formats PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_dataset_formats
  PUBLIC crirl_core crirl_client_io absl::status absl::statusor absl::strings
  PRIVATE PkgConfig::CRIRL_HDF5 PkgConfig::CRIRL_LIBZIP absl::str_format nlohmann_json::nlohmann_json)
