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
