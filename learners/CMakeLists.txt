add_library(homeo_learners
  src/homeokinetic.cc
  src/models.cc
  src/noise.cc
  src/curiosity.cc
  src/actor_critic.cc
  src/gait_matrix.cc
)
add_library(homeo::learners ALIAS homeo_learners)
target_include_directories(homeo_learners PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(homeo_learners PUBLIC Eigen3::Eigen homeo::core)
# The controller step's plain loops (DirectKernel) and the models' update loops are short, with
# trip counts from the robot's channels: -O3 unrolls and vectorises them (homeo bench: the 4x4 and
# 12x12 steps ~1.3x faster than at -O2). No -ffast-math: GCC reorders no sum and contracts nothing
# into FMA on the x86-64 baseline, so every element's arithmetic, and the results, stay the same.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/homeokinetic.cc src/models.cc PROPERTIES COMPILE_OPTIONS "-O3")
endif()
