# Header-only basics shared by every layer (random numbers). Depends on nothing.
add_library(homeo_core INTERFACE)
add_library(homeo::core ALIAS homeo_core)
target_include_directories(homeo_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
