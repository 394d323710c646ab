primer_add_library(cli_commands
  SOURCES commands.cc gait_command.cc mpc_flight_analysis.cc simulate_command.cc
    sensitivity_command.cc
    trim_command.cc study_command.cc report_command.cc
  PUBLIC_DEPS primer::report primer::study primer::control
  PRIVATE_DEPS Boost::program_options)
target_compile_definitions(primer_cli_commands PUBLIC PRIMER_VERSION="${PROJECT_VERSION}")

add_executable(primer main.cc)
target_link_libraries(primer PRIVATE primer::cli_commands)
primer_configure_target(primer)
