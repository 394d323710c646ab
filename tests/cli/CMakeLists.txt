primer_add_test(cli_gait_command_test SOURCES gait_command_test.cc DEPS primer::cli_commands)
primer_add_test(cli_simulate_command_test SOURCES simulate_command_test.cc DEPS primer::cli_commands)
primer_add_test(cli_sensitivity_command_test SOURCES sensitivity_command_test.cc
                DEPS primer::cli_commands)
# The real binary, run as a subprocess (PRIMER_BINARY_DIR/src/cli/primer).
primer_add_test(cli_primer_binary_test SOURCES primer_binary_test.cc DEPS primer::cli_commands)
add_dependencies(cli_primer_binary_test primer)
# Two trims of the Aerobat: label "slow" (the ASan stage leaves it out).
primer_add_test(cli_trim_command_test SOURCES trim_command_test.cc DEPS primer::cli_commands
                LABELS slow)
# primer study / primer report on the tiny study (tests/study/data/tiny.yaml): kill -9 and
# resume, --jobs 2, two MPI ranks (when built with MPI), bad study files.
primer_add_test(cli_study_command_test SOURCES study_command_test.cc DEPS primer::cli_commands)
add_dependencies(cli_study_command_test primer)
