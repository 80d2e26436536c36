add_library(homeo_kinds
  src/fields.cc
  src/registry.cc
  src/mobile.cc
  src/robot_toy1d.cc
  src/robot_pendulum.cc
  src/robot_rover.cc
  src/robot_sphere.cc
  src/robot_hexapod.cc
  src/robot_wentelteefje.cc
  src/controller_homeokinetic.cc
  src/controller_noise.cc
  src/controller_curiosity.cc
  src/controller_actor_critic.cc
  src/controller_hk_actor_critic.cc
  src/controller_gait_matrix.cc
  src/controller_energy_pump.cc
  src/model_linear.cc
  src/model_rls.cc
  src/model_lwr.cc
  src/model_esn.cc
  src/model_rtrl.cc
  src/task_swing_up.cc
  src/task_walking.cc
)
add_library(homeo::kinds ALIAS homeo_kinds)
target_include_directories(homeo_kinds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(homeo_kinds PUBLIC homeo::robots homeo::learners homeo::analysis homeo::core)
