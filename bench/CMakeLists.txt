file(GLOB bench_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
list(REMOVE_ITEM bench_files ${CMAKE_CURRENT_SOURCE_DIR}/job_store_bench.cc)
# The job stores' cost per job (SQLite, PostgreSQL).
add_executable(job_store_bench job_store_bench.cc)
target_link_libraries(job_store_bench PRIVATE crirl_jobs benchmark::benchmark)
foreach(file ${bench_files})
  get_filename_component(name ${file} NAME_WE)
  add_executable(${name} ${file})
  target_link_libraries(${name} PRIVATE crirl_experiments crirl_eval crirl_baselines crirl_envs
    crirl_core benchmark::benchmark)
endforeach()

# Not a benchmark: the grid-DP proxy of FQI for screening Car on the Hill
# rewards (bench/car_fqi_proxy.cc, docs/results.md).
add_executable(car_fqi_proxy car_fqi_proxy.cc)
target_link_libraries(car_fqi_proxy PRIVATE crirl_experiments crirl_eval crirl_baselines
  crirl_envs crirl_core)

# Before/after in one run (bench/run.sh, docs/benchmarks.md): with
# -DCRIRL_BASELINE_CORE=/path/to/old/libcrirl_core.a and
# -DCRIRL_BASELINE_SOURCE=<a checkout of the same commit> the scaling
# benchmarks are also compiled against the old headers and linked against
# that archive (listed first, so its objects win) as <name>_before. Only
# benchmarks whose calls exist in both versions.
set(CRIRL_BASELINE_CORE "" CACHE FILEPATH "libcrirl_core.a of the baseline for *_before benchmarks")
set(CRIRL_BASELINE_SOURCE "" CACHE PATH "source tree of the baseline (its core/ headers)")
if(CRIRL_BASELINE_CORE AND CRIRL_BASELINE_SOURCE)
  foreach(name finite_scaling_bench continuous_scaling_bench)
    add_executable(${name}_before ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cc)
    target_compile_definitions(${name}_before PRIVATE CRIRL_BASELINE=1)
    # A baseline from before core/ had folders (bench/core_headers.h).
    if(EXISTS ${CRIRL_BASELINE_SOURCE}/core/finite_mdp.h)
      target_compile_definitions(${name}_before PRIVATE CRIRL_BASELINE_FLAT_CORE=1)
    endif()
    target_include_directories(${name}_before BEFORE PRIVATE ${CRIRL_BASELINE_SOURCE})
    target_link_libraries(${name}_before PRIVATE ${CRIRL_BASELINE_CORE} crirl_envs crirl_core
                          benchmark::benchmark)
  endforeach()
endif()

# Issue 23's 2D LQG study (docs/results.md, "2D LQG"): a program, not a benchmark.
add_executable(lqg2d_generalize_study lqg2d_generalize_study.cc)
target_link_libraries(lqg2d_generalize_study PRIVATE crirl_experiments crirl_eval crirl_envs
  crirl_core)
