add_library(homeo_run
  src/recorder.cc
  src/trial.cc
  src/learning_run.cc
  src/run_dir.cc
  src/study.cc
  src/shard.cc
  src/filesystem.cc
  src/stage.cc
  src/merge.cc
  src/rates.cc
  src/archive.cc
  src/verify.cc
)
add_library(homeo::run ALIAS homeo_run)
target_include_directories(homeo_run PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(homeo_run PUBLIC homeo::spec homeo::data PRIVATE TBB::tbb Threads::Threads tomlplusplus::tomlplusplus homeo_build_info)
