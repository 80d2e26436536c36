add_library(homeo_robots
  src/ode_world.cc
  src/bare_car.cc
  src/toy1d.cc
  src/pendulum.cc
  src/rover.cc
  src/sphere.cc
  src/terrain.cc
  src/hexapod.cc
  src/wentelteefje.cc
)
add_library(homeo::robots ALIAS homeo_robots)
target_include_directories(homeo_robots PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(homeo_robots PUBLIC Eigen3::Eigen homeo::core PRIVATE PkgConfig::ODE)
