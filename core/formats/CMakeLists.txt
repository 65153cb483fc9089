# crirl_formats: file formats shared by the client (CLI) and the server:
# trajectory / feature CSV readers on one lexer, result and reward-model
# JSON, SVG plots and heat maps, and the readers / writers of the field's
# trajectory formats behind one interface (dataset_reader.h): Minari / D4RL
# HDF5 (libhdf5), imitation's npz (libzip + a .npy reader), JSONL, foreign
# CSV / TSV. Depends only on the math's types.
# pkg-config: FindHDF5 try-compiles C (the project is CXX only) and Debian's
# libzip CMake config demands the zipcmp tools (package zipcmp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CRIRL_HDF5 REQUIRED IMPORTED_TARGET hdf5)
pkg_check_modules(CRIRL_LIBZIP REQUIRED IMPORTED_TARGET libzip)
# LZF-compressed HDF5 (h5py's compression="lzf"): hdf5_lzf_filter.h says
# why crirl registers the filter itself rather than using hdf5-plugin-lzf.
pkg_check_modules(CRIRL_LZF REQUIRED IMPORTED_TARGET liblzf)
add_library(crirl_formats STATIC
  continuous_csv.cc
  csv.cc
  curves_csv.cc
  dataset_reader.cc
  episode_arrays.cc
  hdf5_dataset.cc
  hdf5_writer.cc
  hdf5_lzf_filter.cc
  json_values.cc
  minari_metadata.cc
  jsonl_dataset.cc
  npy.cc
  npz_dataset.cc
  result_json.cc
  reward_model_json.cc
  svg_heatmap.cc
  svg_plot.cc)
target_link_libraries(crirl_formats PUBLIC crirl_core nlohmann_json::nlohmann_json
  absl::status absl::statusor absl::strings
  PRIVATE absl::str_format PkgConfig::CRIRL_HDF5 PkgConfig::CRIRL_LIBZIP
  PkgConfig::CRIRL_LZF)

# crirl_svg_render: SVG -> PNG / PDF (librsvg + cairo) for `crirl plot
# --format`. Its own target so that only the CLI loads librsvg, cairo and
# glib (svg_render.h); GLOBAL so tests can decode the PNGs with cairo.
pkg_check_modules(CRIRL_RSVG REQUIRED IMPORTED_TARGET GLOBAL librsvg-2.0 cairo)
add_library(crirl_svg_render STATIC svg_render.cc)
target_include_directories(crirl_svg_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(crirl_svg_render PUBLIC absl::status absl::statusor
  PRIVATE absl::strings PkgConfig::CRIRL_RSVG)
