#include <filesystem>
#include <ostream>

#include <boost/program_options.hpp>

#include "cli/commands.h"
#include "cli/options.h"
#include "common/error.h"
#include "common/output.h"
#include "common/yaml_reader.h"
#include "report/study_report.h"
#include "study/results_store.h"

namespace primer::cli {

namespace po = boost::program_options;

int RunReport(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::string dir;
  po::options_description options(
      "primer report DIR: rebuilds DIR/report.html of a design study from the files in DIR\n"
      "alone (summary.json and evaluations.jsonl; nothing is recomputed). The study must be\n"
      "finished (its marker says complete).\n\noptions");
  options.add_options()("help,h", "show this help");
  po::options_description hidden;
  hidden.add_options()("dir", po::value(&dir));
  po::options_description all;
  all.add(options).add(hidden);
  po::positional_options_description positional;
  positional.add("dir", 1);
  po::variables_map vm;
  po::store(ParseCommandLine(args, all, positional), vm);
  if (vm.count("help")) {
    out << "usage: primer report DIR\n\n" << options
        << "\nExit codes: 0 written, 2 not a finished study directory (or damaged files).\n";
    return kExitSuccess;
  }
  po::notify(vm);
  PRIMER_THROW_UNLESS(!dir.empty(), "primer report needs a study directory (DIR)");
  namespace fs = std::filesystem;
  std::error_code ec;
  PRIMER_THROW_UNLESS(fs::is_directory(dir, ec), "'", dir, "' is not a directory");
  const nlohmann::json marker = study::ReadMarker(dir);
  PRIMER_THROW_UNLESS(marker.value("command", "") == "study", "'", dir,
                      "' is not a study directory (its marker is not primer study's)");
  PRIMER_THROW_UNLESS(marker.value("complete", false), "'", dir,
                      "' holds an unfinished study; finish it with primer study --resume first");
  const std::string summary_path = (fs::path(dir) / "summary.json").string();
  const nlohmann::json summary =
      nlohmann::json::parse(ReadTextFile(summary_path, "study summary"), nullptr, false);
  PRIMER_THROW_UNLESS(summary.is_object(), summary_path, ": does not parse as JSON");
  const std::vector<study::EvaluationRecord> records = study::ReadLog(dir);
  const std::string html = report::RenderStudyReport(summary, records, dir);
  const std::string target = (fs::path(dir) / "report.html").string();
  WriteFileAtomically(target, html);
  (void)err;
  out << "wrote " << target << "\n";
  return kExitSuccess;
}

}  // namespace primer::cli
