#include "cli/commands.h"

#include <exception>
#include <ostream>

#include <boost/program_options/errors.hpp>

#include "aero/aero_code.h"
#include "common/error.h"
#include "control/jet_code.h"

namespace primer::cli {
namespace {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(const std::vector<std::string>&, std::ostream&, std::ostream&);
};

// Commands of DESIGN.md that are not built yet are listed, and say so when called.
constexpr Command kCommands[] = {
    {"gait", "one wing's gait over a crank cycle (CSV + summary JSON)", &RunGait},
    {"sensitivity", "rank primer sites (sensitivity JSON/CSV, HTML report)", &RunSensitivity},
    {"simulate", "fly the full plant (trajectory CSV, summary JSON, HTML report)", &RunSimulate},
    {"trim", "periodic orbit and Floquet multipliers of the plant (trim JSON, plant file)",
     &RunTrim},
    {"study", "run a design study (evaluations, best design, summary, HTML report)", &RunStudy},
    {"report", "rebuild a study's report from its results on disk", &RunReport},
};

void Usage(std::ostream& out) {
  out << "usage: primer <command> [options]\n\ncommands:\n";
  for (const Command& c : kCommands) out << "  " << c.name << "\t" << c.summary << "\n";
  out << "\n'primer <command> --help' describes a command's options; 'primer --version' "
         "prints the version.\n";
}

}  // namespace

int Run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  if (args.empty()) {
    Usage(err);
    return kExitBadInput;
  }
  const std::string& name = args[0];
  if (name == "--help" || name == "-h" || name == "help") {
    Usage(out);
    return kExitSuccess;
  }
  if (name == "--version" || name == "version") {
    out << "primer " << kVersion << "\n";
    return kExitSuccess;
  }
  const Command* command = nullptr;
  for (const Command& c : kCommands) {
    if (name == c.name) command = &c;
  }
  if (command == nullptr) {
    err << "error: unknown command '" << name << "'\n";
    Usage(err);
    return kExitBadInput;
  }
  if (command->run == nullptr) {
    err << "error: 'primer " << name << "' is not implemented yet\n";
    return kExitFailedRun;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  try {
    // The commands that may build the MPC's predictor read PRIMER_JET_CODE
    // (control/jet_code.h), every one that evaluates aerodynamics PRIMER_AERO_CODE
    // (aero/aero_code.h): a bad value is refused here, before any work or output.
    if (name == "simulate" || name == "study") control::DefaultJetCode();
    aero::internal::AeroCodeFromEnvironment();
    return command->run(rest, out, err);
  } catch (const Error& e) {
    err << "error: " << e.what() << "\n(see 'primer " << name << " --help')\n";
    return kExitBadInput;
  } catch (const boost::program_options::error& e) {
    err << "error: " << e.what() << "\n(see 'primer " << name << " --help')\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    err << "error: internal: " << e.what() << "\n";
    return kExitFailedRun;
  }
}

}  // namespace primer::cli
