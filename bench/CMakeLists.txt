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
