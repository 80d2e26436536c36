add_executable(homeo main.cc archive_commands.cc bench.cc cluster_commands.cc command_line.cc exit_codes.cc progress.cc)
target_link_libraries(homeo PRIVATE homeo::report homeo::cluster homeo::run Boost::program_options TBB::tbb homeo_build_info)
