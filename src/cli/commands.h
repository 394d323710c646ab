#pragma once

/// @file
/// The `primer` command line. Exit codes: 0 success, 2 bad input (the message names file,
/// line and field where there is one), 1 a run that failed or produced an unusable result.

#include <iosfwd>
#include <string>
#include <vector>

namespace primer::cli {

inline constexpr int kExitSuccess = 0;
inline constexpr int kExitFailedRun = 1;
inline constexpr int kExitBadInput = 2;

/// The project version (CMake's PROJECT_VERSION), printed by `primer --version`.
inline constexpr const char* kVersion = PRIMER_VERSION;

/// Runs `primer <args...>`, or `primer --version` (args excludes the program name), printing
/// to out/err.
/// Never throws: every error becomes a message on `err` and an exit code.
int Run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

/// `primer gait ...` (args after the command name). Throws primer::Error or
/// boost::program_options errors for bad input; Run() turns them into exit code 2.
int RunGait(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

/// `primer sensitivity ...` (args after the command name): rank primer sites, DESIGN.md "The
/// command line". Throws primer::Error (bad site names: naming them and listing the valid
/// ones) or boost::program_options errors for bad input (exit 2); returns kExitBadInput if
/// the nominal linkage cannot close, kExitFailedRun for another unusable result.
int RunSensitivity(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

/// `primer simulate ...` (args after the command name): the full plant, DESIGN.md "The command
/// line". Throws primer::Error or boost::program_options errors for bad input (exit 2);
/// returns kExitFailedRun for a run that failed or is unusable, and for `--controller mpc`
/// until the controller exists.
int RunSimulate(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

/// `primer trim ...` (args after the command name): the periodic orbit and its Floquet
/// multipliers, DESIGN.md "The command line". Throws primer::Error or boost::program_options
/// errors for bad input (exit 2); returns kExitFailedRun if no orbit is found.
int RunTrim(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

/// `primer study STUDY.yaml ...` (args after the command name): a design study, DESIGN.md
/// "The command line". Throws primer::Error (bad study file: file, line and key) or
/// boost::program_options errors for bad input (exit 2); returns kExitFailedRun if no design
/// passed validation.
int RunStudy(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

/// `primer report DIR`: rebuilds a study's report.html from the files in DIR. Throws
/// primer::Error for a directory that is not a finished study (exit 2).
int RunReport(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace primer::cli
